#include "leaf_reader.h"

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

}  // namespace

Tree readLeaf(const JsonInput& in, const NodeKind& kind, const json& obj, const Where& w) {
    if (kind.nodeClass == NodeClass::Skeleton) return readSkeletal(in, kind.skeleton, obj, w);
    if (kind.nodeClass == NodeClass::Shape) return readShape(in, kind.shape, obj, w);
    in.fail(w, "internal: not a leaf");
}

}  // namespace blobtree::detail
