#include "leaf_reader.h"

#include <blobtree/io/particle_files.h>

#include <algorithm>
#include <initializer_list>
#include <limits>
#include <utility>

namespace blobtree::detail {

namespace {

/// A parameters() visitor that reads each parameter from the leaf's object. Every parameter
/// is required. The skeleton's or shape's validate() (run by the tree builder afterwards)
/// checks what the JSON types do not: counts beyond the JSON shape, ranges, degeneracies.
class ParameterReader {
  public:
    ParameterReader(const JsonInput& in, const json& obj, const Where& w)
        : m_in(in), m_obj(obj), m_w(w) {}

    void point(const char* name, Vec3& p) const { p = m_in.requireVec3(m_obj, m_w, name); }

    void points(const char* name, std::initializer_list<Vec3*> ps) const {
        m_in.fixedPoints(value(name), m_w.key(name), ps.begin(), ps.size());
    }

    /// Any number of points: validate() refuses fewer than @p minCount in its own words, after
    /// every point has been read.
    void pointList(const char* name, std::vector<Vec3>& ps, std::size_t /*minCount*/) const {
        ps = m_in.points(value(name), m_w.key(name));
    }

    void number(const char* name, Real& x) const { x = m_in.requireReal(m_obj, m_w, name); }

    void numbers(const char* name, Real* first, std::size_t count) const {
        m_in.numbers(value(name), m_w.key(name), first, count, true);
    }
    void coefficients(const char* name, Real* first, std::size_t count) const {
        m_in.numbers(value(name), m_w.key(name), first, count, false);
    }

    void terms(const char* name, std::vector<PolynomialTerm>& out) const {
        const json& list = value(name);
        Where wl = m_w.key(name);
        m_in.array(list, wl, "an array of terms [c, i, j, k]");
        out.clear();
        out.reserve(list.size());
        for (std::size_t t = 0; t < list.size(); ++t)
            out.push_back(term(list[t], wl.at(static_cast<std::int64_t>(t))));
    }

  private:
    const json& value(const char* name) const { return m_in.require(m_obj, m_w, name); }

    /// A term [c, i, j, k]: any finite coefficient, powers in [0, maxPolynomialPower].
    PolynomialTerm term(const json& v, const Where& w) const {
        m_in.array(v, w, "a term [c, i, j, k]");
        if (v.size() != 4) {
            m_in.fail(w, "must be [c, i, j, k] (4 numbers), got " + std::to_string(v.size()));
        }
        PolynomialTerm pt;
        pt.c = m_in.real(v[0], w.at(0), false);
        int maxPower = m_in.limits().maxPolynomialPower;
        pt.i = static_cast<int>(m_in.integer(v[1], w.at(1), 0, maxPower));
        pt.j = static_cast<int>(m_in.integer(v[2], w.at(2), 0, maxPower));
        pt.k = static_cast<int>(m_in.integer(v[3], w.at(3), 0, maxPower));
        return pt;
    }

    const JsonInput& m_in;
    const json& m_obj;
    Where m_w;
};

struct KernelName {
    const char* name;
    KernelType type;
};

const KernelName kKernels[] = {{"wyvill", KernelType::Wyvill},
                               {"poly", KernelType::Poly},
                               {"metaball", KernelType::Metaball},
                               {"blinn", KernelType::Blinn},
                               {"inverse_square", KernelType::InverseSquare},
                               {"cubic_spline", KernelType::CubicSpline}};

/// The kernel type named by "kernel" (default "wyvill"), its name in @p name.
KernelType kernelType(const JsonInput& in, const json& obj, const Where& w, std::string& name) {
    name = "wyvill";
    const json* k = JsonInput::find(obj, "kernel");
    if (!k) return KernelType::Wyvill;
    name = in.string(*k, w.key("kernel"));
    for (const KernelName& e : kKernels) {
        if (name == e.name) return e.type;
    }
    std::vector<const char*> names;
    for (const KernelName& e : kKernels) names.push_back(e.name);
    in.fail(w.key("kernel"), "unknown kernel \"" + name + "\"" + suggestion(name, names) +
                                 "; expected one of " + joined(names));
}

/// A skeletal primitive's kernel: "kernel", and "exponent" (poly) or "blobbiness" (blinn).
KernelSpec kernel(const JsonInput& in, const json& obj, const Where& w) {
    KernelSpec spec = KernelSpec::wyvill();
    std::string name;
    spec.type = kernelType(in, obj, w, name);
    if (const json* exponent = JsonInput::find(obj, "exponent")) {
        if (spec.type != KernelType::Poly) {
            in.fail(w.key("exponent"),
                    "is a parameter of kernel \"poly\" only (the kernel is \"" + name + "\")");
        }
        spec.exponent = static_cast<int>(in.integer(*exponent, w.key("exponent"),
                                                    std::numeric_limits<int>::min(),
                                                    std::numeric_limits<int>::max()));
    }
    if (const json* blobbiness = JsonInput::find(obj, "blobbiness")) {
        if (spec.type != KernelType::Blinn) {
            in.fail(w.key("blobbiness"),
                    "is a parameter of kernel \"blinn\" only (the kernel is \"" + name + "\")");
        }
        spec.blobbiness = in.real(*blobbiness, w.key("blobbiness"));
    }
    return spec;
}

/// A skeletal primitive: radius, strength and kernel, then the skeleton's parameters.
Tree readSkeletal(const JsonInput& in, SkeletonType type, const json& obj, const Where& w) {
    Real radius = in.requireReal(obj, w, "radius");
    Real strength = in.optionalReal(obj, w, "strength", 1);
    KernelSpec k = kernel(in, obj, w);
    ParameterReader reader(in, obj, w);
    return visitSkeletonType(type, [&](auto tag) {
        using S = typename decltype(tag)::type;
        S skeleton{};
        S::parameters(skeleton, reader);
        return in.built(w, [&] {
            return primitive(Primitive{std::move(skeleton), radius, strength, k});
        });
    });
}

/// An implicit shape: the parameters of its type, into a default shape of that type (as the
/// ImplicitShape constructors make it).
Tree readShape(const JsonInput& in, ShapeType type, const json& obj, const Where& w) {
    ImplicitShape shape;
    shape.type = type;
    ParameterReader reader(in, obj, w);
    ImplicitShape::parameters(shape, reader);
    return in.built(w, [&] { return implicit(shape); });
}

/// A particle file's path as the scene names it, relative to the scene file's directory
/// (to the working directory for standard input).
std::string particlePath(const std::string& sceneFile, const std::string& path) {
    if (path.empty() || path[0] == '/' || sceneFile == "<stdin>") return path;
    std::size_t slash = sceneFile.rfind('/');
    if (slash == std::string::npos) return path;
    return sceneFile.substr(0, slash + 1) + path;
}

/// "positions": an array of points [[x, y, z], ...] or a flat array of 3N numbers.
std::vector<Vec3> inlinePositions(const JsonInput& in, const json& v, const Where& w) {
    in.array(v, w, "an array of points [x, y, z] or a flat array of 3N numbers");
    if (v.empty() || !v[0].is_number()) return in.points(v, w);
    if (v.size() % 3 != 0)
        in.fail(w, "is a flat array of " + std::to_string(v.size()) +
                       " numbers, not a multiple of 3 (x, y, z per particle)");
    std::vector<Vec3> out(v.size() / 3);
    for (std::size_t i = 0; i < out.size(); ++i)
        for (int a = 0; a < 3; ++a)
            out[i][a] = in.real(v[3 * i + std::size_t(a)],
                                w.at(static_cast<std::int64_t>(3 * i + std::size_t(a))));
    return out;
}

/// A per-particle array of @p n numbers (radius, strength).
std::vector<Real> perParticle(const JsonInput& in, const json& v, const Where& w, std::size_t n,
                              const char* what) {
    if (v.size() != n)
        in.fail(w, "has " + std::to_string(v.size()) + " " + what + " for " + std::to_string(n) +
                       " particles");
    std::vector<Real> out(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = in.real(v[i], w.at(static_cast<std::int64_t>(i)));
    return out;
}

/// A particle set: its centres inline ("positions") or from a file ("file", "format"), the
/// support radius (a number, an array, or "particle_radius" and "smoothing_length" in SPH
/// units), strengths, kernel and weights.
Tree readParticles(const JsonInput& in, const json& obj, const Where& w) {
    const json* file = JsonInput::find(obj, "file");
    const json* positions = JsonInput::find(obj, "positions");
    if (file && positions) in.fail(w, "takes \"file\" or \"positions\", not both");
    if (!file && !positions)
        in.fail(w, "needs \"file\" (a particle file) or \"positions\" (the centres)");
    ParticleInput p;
    ParticleArrays arrays;
    if (positions) {
        if (JsonInput::find(obj, "format"))
            in.fail(w.key("format"), "applies to \"file\" only");
        arrays.positions = inlinePositions(in, *positions, w.key("positions"));
    } else {
        const std::string& path = in.string(*file, w.key("file"));
        ParticleFormat format = ParticleFormat::Xyz;
        try {
            if (const json* f = JsonInput::find(obj, "format")) {
                const std::string& name = in.string(*f, w.key("format"));
                if (!particleFormatFromName(name, format))
                    in.fail(w.key("format"), "unknown particle file format \"" + name +
                                                 "\"; expected one of vtk, ply, xyz, csv, pdb, cif");
                p.format = name;
            } else {
                format = particleFormatFromPath(path);
            }
            arrays = blobtree::readParticles(particlePath(in.file(), path), format,
                                             in.limits().maxParticleFileBytes);
        } catch (const IoError& e) {
            in.fail(w.key("file"), e.what());
        }
        p.file = path;
    }
    const std::size_t n = arrays.positions.size();
    p.positions = std::make_shared<const std::vector<Vec3>>(std::move(arrays.positions));
    // Support radius
    const json* radius = JsonInput::find(obj, "radius");
    const json* particleRadius = JsonInput::find(obj, "particle_radius");
    const json* smoothing = JsonInput::find(obj, "smoothing_length");
    if (radius && particleRadius)
        in.fail(w, "takes \"radius\" (the support radius) or \"particle_radius\", not both");
    if (smoothing && !particleRadius)
        in.fail(w.key("smoothing_length"), "is in units of \"particle_radius\", which is missing");
    if (radius && radius->is_array()) {
        p.radii = std::make_shared<const std::vector<Real>>(
            perParticle(in, *radius, w.key("radius"), n, "radii"));
    } else if (radius) {
        p.radius = in.real(*radius, w.key("radius"));
    } else if (particleRadius) {
        p.particleRadius = in.real(*particleRadius, w.key("particle_radius"));
        if (!(p.particleRadius > 0))
            in.fail(w.key("particle_radius"), "must be > 0, got " + formatReal(p.particleRadius));
        p.smoothingLength = smoothing ? in.real(*smoothing, w.key("smoothing_length")) : 2;
        if (!(p.smoothingLength > 0))
            in.fail(w.key("smoothing_length"),
                    "must be > 0, got " + formatReal(p.smoothingLength));
        // The cubic spline's compact support is twice the smoothing length
        p.radius = 2 * p.smoothingLength * p.particleRadius;
    } else if (!arrays.radius.empty()) {
        p.radii = std::make_shared<const std::vector<Real>>(std::move(arrays.radius));
    } else {
        in.fail(w, "needs \"radius\" (the support radius), \"particle_radius\", or a file "
                   "with a radius for each particle");
    }
    // Strength
    const json* strength = JsonInput::find(obj, "strength");
    if (strength && strength->is_array()) {
        p.strengths = std::make_shared<const std::vector<Real>>(
            perParticle(in, *strength, w.key("strength"), n, "strengths"));
    } else if (strength) {
        p.strength = in.real(*strength, w.key("strength"));
    } else if (!arrays.strength.empty()) {
        p.strengths = std::make_shared<const std::vector<Real>>(std::move(arrays.strength));
    }
    p.kernel = kernel(in, obj, w);
    if (const json* weights = JsonInput::find(obj, "weights")) {
        const std::string& name = in.string(*weights, w.key("weights"));
        if (name == "sph") p.weights = ParticleWeights::Sph;
        else if (name != "none")
            in.fail(w.key("weights"), "unknown weights \"" + name + "\"" +
                                          suggestion(name, std::vector<const char*>{"sph", "none"}) +
                                          "; expected \"sph\" or \"none\"");
    }
    return in.built(w, [&] { return particles(std::move(p)); });
}

}  // namespace

Tree readLeaf(const JsonInput& in, const NodeKind& kind, const json& obj, const Where& w) {
    if (kind.nodeClass == NodeClass::Skeleton) return readSkeletal(in, kind.skeleton, obj, w);
    if (kind.nodeClass == NodeClass::Shape) return readShape(in, kind.shape, obj, w);
    if (kind.nodeClass == NodeClass::Particles) return readParticles(in, obj, w);
    in.fail(w, "internal: not a leaf");
}

}  // namespace blobtree::detail
