/// Scene loading: JSON text -> validated DOM -> Tree, built post-order with an explicit stack.

#include <blobtree/io/file.h>
#include <blobtree/scene/scene.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <iterator>
#include <limits>
#include <string_view>
#include <unordered_map>

#include "json_document.h"

namespace blobtree {

namespace {

using json = nlohmann::json;
using detail::PathStep;

enum class Kind : std::uint8_t {
    Point,
    Segment,
    Triangle,
    Polygon,
    Circle,
    Box,
    Sphere,
    Cube,
    Torus,
    Cylinder,
    Paraboloid,
    Hyperboloid,
    Quadric,
    Superellipsoid,
    Supertoroid,
    Ratioquadric,
    Polynomial,
    Sum,
    Max,
    Min,
    Difference,
    Transform,
    Ref
};

struct KindInfo {
    const char* name;
    Kind kind;
    /// Keys besides "type"; skeletal leaves also take the kernel keys.
    std::vector<const char*> keys;
};

const std::vector<const char*> kSkeletalKeys = {"radius", "strength", "kernel", "exponent",
                                                "blobbiness"};

const std::vector<KindInfo>& kindTable() {
    static const std::vector<KindInfo> table = {
        {"point", Kind::Point, {"center"}},
        {"segment", Kind::Segment, {"a", "b"}},
        {"triangle", Kind::Triangle, {"vertices"}},
        {"polygon", Kind::Polygon, {"vertices"}},
        {"circle", Kind::Circle, {"center", "normal", "circle_radius"}},
        {"box", Kind::Box, {"min", "max"}},
        {"sphere", Kind::Sphere, {"center", "radius"}},
        {"cube", Kind::Cube, {"min", "max"}},
        {"torus", Kind::Torus, {"major", "minor"}},
        {"cylinder", Kind::Cylinder, {"radius"}},
        {"paraboloid", Kind::Paraboloid, {}},
        {"hyperboloid", Kind::Hyperboloid, {}},
        {"quadric", Kind::Quadric, {"coefficients"}},
        {"superellipsoid", Kind::Superellipsoid, {"exponents"}},
        {"supertoroid", Kind::Supertoroid, {"major", "minor", "exponents"}},
        {"ratioquadric", Kind::Ratioquadric, {"exponents"}},
        {"polynomial", Kind::Polynomial, {"terms"}},
        {"sum", Kind::Sum, {"children"}},
        {"blend", Kind::Sum, {"children"}},
        {"max", Kind::Max, {"children"}},
        {"union", Kind::Max, {"children"}},
        {"min", Kind::Min, {"children"}},
        {"intersection", Kind::Min, {"children"}},
        {"difference", Kind::Difference, {"children"}},
        {"transform", Kind::Transform, {"child", "matrix", "translate", "rotate", "scale"}},
        {"ref", Kind::Ref, {"name"}},
    };
    return table;
}

bool isSkeletal(Kind k) { return k <= Kind::Box; }
bool isImplicit(Kind k) { return k >= Kind::Sphere && k <= Kind::Polynomial; }

std::string formatReal(Real v) {
    char buf[64];
    std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

/// Levenshtein distance, for "did you mean" hints.
std::size_t editDistance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1] ? 1 : 0)});
            diag = up;
        }
    }
    return row[b.size()];
}

template <typename Names>
std::string suggestion(std::string_view word, const Names& candidates) {
    std::string best;
    std::size_t bestDistance = 3;
    for (const auto& c : candidates) {
        std::string_view cand(c);
        std::size_t d = editDistance(word, cand);
        // A word that begins the candidate ("fov" for "fov_deg") is as good as a near miss
        bool prefix = word.size() >= 3 && cand.size() > word.size() &&
                      cand.compare(0, word.size(), word) == 0;
        if (prefix) d = std::min<std::size_t>(d, 2);
        if (d < bestDistance && d < cand.size()) {
            bestDistance = d;
            best = std::string(cand);
        }
    }
    return best.empty() ? std::string() : " (did you mean \"" + best + "\"?)";
}

template <typename Names>
std::string joined(const Names& names) {
    std::string out;
    for (const auto& n : names) {
        if (!out.empty()) out += ", ";
        out += n;
    }
    return out;
}

std::uint64_t saturatingAdd(std::uint64_t a, std::uint64_t b) {
    std::uint64_t s = a + b;
    return s < a ? std::numeric_limits<std::uint64_t>::max() : s;
}

/// A node of the document: its tree and the sizes of its expansion.
struct Built {
    Tree tree;
    std::uint64_t leaves = 0;  ///< leaves of the expanded tree
    std::uint64_t nodes = 0;   ///< nodes of the expanded tree
    std::uint64_t depth = 0;   ///< longest root-to-leaf path
};

/// A node's place in the document: parent, then key and/or index.
struct Segment {
    std::int64_t parent = -1;
    std::string_view key;
    std::int64_t index = -1;
};

/// A JSON path: a node's segment plus up to four more steps, formatted only on error.
struct Where {
    std::int64_t segment = -1;
    std::array<PathStep, 4> extra{};
    int count = 0;

    Where key(std::string_view k) const { return with(PathStep{k, -1}); }
    Where at(std::int64_t i) const { return with(PathStep{{}, i}); }
    Where with(const PathStep& step) const {
        Where w = *this;
        if (w.count < static_cast<int>(w.extra.size())) {
            w.extra[static_cast<std::size_t>(w.count++)] = step;
        }
        return w;
    }
};

enum class Color : std::uint8_t { White, Grey, Black };

struct Definition {
    std::string_view name;
    const json* value = nullptr;
    std::int64_t segment = -1;
    Color color = Color::White;
    Built built;
};

struct Frame {
    enum class Step : std::uint8_t { Visit, Finish, FinishDefinition };
    Step step = Step::Visit;
    Kind kind = Kind::Sum;
    bool pushResult = true;  ///< FinishDefinition: also leave the result for a ref
    const json* value = nullptr;
    std::int64_t segment = -1;
    std::size_t index = 0;  ///< FinishDefinition: the definition
    std::size_t base = 0;   ///< Finish: size of the result stack before the children
};

class SceneReader {
  public:
    SceneReader(std::string file, const SceneLimits& limits)
        : m_file(std::move(file)), m_limits(limits) {}

    Scene read(const std::string& text) {
        json doc;
        detail::JsonParseFailure failure;
        std::size_t nesting = static_cast<std::size_t>(
            std::min<std::uint64_t>(2 * m_limits.maxDepth + 16, std::uint64_t(1) << 40));
        if (!detail::parseJsonDocument(text, nesting, doc, failure)) {
            throw SceneError(m_file, failure.path, failure.reason);
        }
        return readDocument(doc);
    }

  private:
    // ---- errors and paths

    std::string pathOf(const Where& w) const {
        std::vector<PathStep> steps;
        for (std::int64_t s = w.segment; s >= 0;
             s = m_segments[static_cast<std::size_t>(s)].parent) {
            const Segment& seg = m_segments[static_cast<std::size_t>(s)];
            if (seg.index >= 0) steps.push_back(PathStep{{}, seg.index});
            if (!seg.key.empty()) steps.push_back(PathStep{seg.key, -1});
        }
        std::reverse(steps.begin(), steps.end());
        for (int i = 0; i < w.count; ++i) steps.push_back(w.extra[static_cast<std::size_t>(i)]);
        return detail::formatPath(steps);
    }

    [[noreturn]] void fail(const Where& w, const std::string& reason) const {
        throw SceneError(m_file, pathOf(w), reason);
    }

    /// Rethrows a tree builder's refusal with the node's path and the builder's field.
    [[noreturn]] void failBuilder(const Where& w, const InvalidArgument& e) const {
        std::string path = pathOf(w);
        const std::string& field = e.field();
        if (!field.empty()) {
            if (field[0] != '[' && !path.empty()) path += '.';
            path += field;
        }
        throw SceneError(m_file, path, e.what());
    }

    /// @p make() (a tree builder call), its refusal rethrown by failBuilder.
    template <typename Make>
    Tree built(const Where& w, Make&& make) const {
        try {
            return make();
        } catch (const InvalidArgument& e) {
            failBuilder(w, e);
        }
    }

    std::int64_t addSegment(std::int64_t parent, std::string_view key, std::int64_t index) {
        m_segments.push_back(Segment{parent, key, index});
        return static_cast<std::int64_t>(m_segments.size()) - 1;
    }

    // ---- typed access

    static const json* find(const json& obj, const char* key) {
        json::const_iterator it = obj.find(key);
        return it == obj.end() ? nullptr : &*it;
    }

    const json& require(const json& obj, const Where& w, const char* key) const {
        const json* v = find(obj, key);
        if (!v) fail(w.key(key), "missing (required)");
        return *v;
    }

    const json& object(const json& v, const Where& w, const char* what = "an object") const {
        if (!v.is_object())
            fail(w, std::string("must be ") + what + ", got " + detail::describeValue(v));
        return v;
    }

    /// Refuses keys of @p obj outside "type" (if @p withType) and @p allowed.
    void checkKeys(const json& obj, const Where& w, const std::vector<const char*>& allowed,
                   const std::string& owner, bool withType) const {
        for (json::const_iterator it = obj.begin(); it != obj.end(); ++it) {
            const std::string& k = it.key();
            if (withType && k == "type") continue;
            bool ok =
                std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; });
            if (ok) continue;
            std::vector<const char*> all;
            if (withType) all.push_back("type");
            all.insert(all.end(), allowed.begin(), allowed.end());
            fail(w.key(k),
                 "unknown key for " + owner + suggestion(k, all) + "; allowed: " + joined(all));
        }
    }

    /// A finite number; @p bounded also limits its magnitude.
    Real real(const json& v, const Where& w, bool bounded = true) const {
        if (!v.is_number()) fail(w, "must be a number, got " + detail::describeValue(v));
        Real x = v.get<Real>();
        if (!std::isfinite(x)) fail(w, "must be a finite number, got " + formatReal(x));
        if (bounded && std::fabs(x) > m_limits.maxMagnitude) {
            fail(w, "magnitude " + formatReal(x) + " exceeds the limit " +
                        formatReal(m_limits.maxMagnitude));
        }
        return x;
    }

    Real optionalReal(const json& obj, const Where& w, const char* key, Real fallback) const {
        const json* v = find(obj, key);
        return v ? real(*v, w.key(key)) : fallback;
    }

    /// An integer in [lo, hi]; a number with an integral value (3.0) counts as an integer.
    std::int64_t integer(const json& v, const Where& w, std::int64_t lo, std::int64_t hi) const {
        if (!v.is_number()) fail(w, "must be an integer, got " + detail::describeValue(v));
        std::int64_t n = 0;
        bool inRange = true;
        if (v.is_number_unsigned()) {
            json::number_unsigned_t u = v.get<json::number_unsigned_t>();
            inRange = u <= static_cast<json::number_unsigned_t>(hi);
            n = inRange ? static_cast<std::int64_t>(u) : hi;
        } else if (v.is_number_integer()) {
            n = v.get<std::int64_t>();
        } else {
            Real x = v.get<Real>();
            if (!std::isfinite(x) || std::floor(x) != x) {
                fail(w, "must be an integer, got " + detail::describeValue(v));
            }
            if (x < -9.2e18 || x > 9.2e18) {
                inRange = false;
            } else {
                n = static_cast<std::int64_t>(x);
            }
        }
        if (!inRange || n < lo || n > hi) {
            fail(w, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                        "], got " + v.dump());
        }
        return n;
    }

    const std::string& string(const json& v, const Where& w) const {
        if (!v.is_string()) fail(w, "must be a string, got " + detail::describeValue(v));
        return v.get_ref<const std::string&>();
    }

    const json& array(const json& v, const Where& w, const char* what) const {
        if (!v.is_array())
            fail(w, std::string("must be ") + what + ", got " + detail::describeValue(v));
        return v;
    }

    /// An array of exactly @p n numbers.
    template <std::size_t N>
    std::array<Real, N> numbers(const json& v, const Where& w, bool bounded = true) const {
        std::string what = "an array of " + std::to_string(N) + " numbers";
        array(v, w, what.c_str());
        if (v.size() != N) {
            fail(w, "must have " + std::to_string(N) + " numbers, got " + std::to_string(v.size()));
        }
        std::array<Real, N> out{};
        for (std::size_t i = 0; i < N; ++i)
            out[i] = real(v[i], w.at(static_cast<std::int64_t>(i)), bounded);
        return out;
    }

    Vec3 vec3(const json& v, const Where& w) const {
        std::array<Real, 3> a = numbers<3>(v, w);
        return Vec3(a[0], a[1], a[2]);
    }

    Vec3 requireVec3(const json& obj, const Where& w, const char* key) const {
        return vec3(require(obj, w, key), w.key(key));
    }

    Real requireReal(const json& obj, const Where& w, const char* key) const {
        return real(require(obj, w, key), w.key(key));
    }

    /// An array of at least @p minCount points.
    std::vector<Vec3> points(const json& v, const Where& w, std::size_t minCount) const {
        array(v, w, "an array of points [x, y, z]");
        if (v.size() < minCount) {
            fail(w, "must have at least " + std::to_string(minCount) + " points, got " +
                        std::to_string(v.size()));
        }
        std::vector<Vec3> out;
        out.reserve(v.size());
        for (std::size_t i = 0; i < v.size(); ++i)
            out.push_back(vec3(v[i], w.at(static_cast<std::int64_t>(i))));
        return out;
    }

    // ---- nodes

    KernelSpec kernel(const json& obj, const Where& w) const {
        KernelSpec spec = KernelSpec::wyvill();
        std::string name = "wyvill";
        if (const json* k = find(obj, "kernel")) {
            name = string(*k, w.key("kernel"));
            static const std::vector<std::pair<const char*, KernelType>> kernels = {
                {"wyvill", KernelType::Wyvill},
                {"poly", KernelType::Poly},
                {"metaball", KernelType::Metaball},
                {"blinn", KernelType::Blinn},
                {"inverse_square", KernelType::InverseSquare}};
            auto it = std::find_if(kernels.begin(), kernels.end(),
                                   [&](const auto& e) { return name == e.first; });
            if (it == kernels.end()) {
                std::vector<const char*> names;
                for (const auto& e : kernels) names.push_back(e.first);
                fail(w.key("kernel"), "unknown kernel \"" + name + "\"" + suggestion(name, names) +
                                          "; expected one of " + joined(names));
            }
            spec.type = it->second;
        }
        const json* exponent = find(obj, "exponent");
        const json* blobbiness = find(obj, "blobbiness");
        if (exponent) {
            if (spec.type != KernelType::Poly) {
                fail(w.key("exponent"),
                     "is a parameter of kernel \"poly\" only (the kernel is \"" + name + "\")");
            }
            spec.exponent = static_cast<int>(integer(*exponent, w.key("exponent"),
                                                     std::numeric_limits<int>::min(),
                                                     std::numeric_limits<int>::max()));
        }
        if (blobbiness) {
            if (spec.type != KernelType::Blinn) {
                fail(w.key("blobbiness"),
                     "is a parameter of kernel \"blinn\" only (the kernel is \"" + name + "\")");
            }
            spec.blobbiness = real(*blobbiness, w.key("blobbiness"));
        }
        return spec;
    }

    Tree skeletal(Kind kind, const json& obj, const Where& w) const {
        Real radius = requireReal(obj, w, "radius");
        Real strength = optionalReal(obj, w, "strength", 1);
        KernelSpec k = kernel(obj, w);
        switch (kind) {
            case Kind::Point: {
                Vec3 c = requireVec3(obj, w, "center");
                return built(w, [&] { return point(c, radius, strength, k); });
            }
            case Kind::Segment: {
                Vec3 a = requireVec3(obj, w, "a");
                Vec3 b = requireVec3(obj, w, "b");
                return built(w, [&] { return segment(a, b, radius, strength, k); });
            }
            case Kind::Triangle: {
                const json& v = require(obj, w, "vertices");
                Where wv = w.key("vertices");
                array(v, wv, "an array of 3 points");
                if (v.size() != 3) fail(wv, "must have 3 points, got " + std::to_string(v.size()));
                std::vector<Vec3> p = points(v, wv, 3);
                return built(w, [&] { return triangle(p[0], p[1], p[2], radius, strength, k); });
            }
            case Kind::Polygon: {
                std::vector<Vec3> p = points(require(obj, w, "vertices"), w.key("vertices"), 0);
                return built(w, [&] { return polygon(std::move(p), radius, strength, k); });
            }
            case Kind::Circle: {
                Vec3 c = requireVec3(obj, w, "center");
                Vec3 n = requireVec3(obj, w, "normal");
                Real r = requireReal(obj, w, "circle_radius");
                return built(w, [&] { return circle(c, n, r, radius, strength, k); });
            }
            case Kind::Box: {
                Vec3 lo = requireVec3(obj, w, "min");
                Vec3 hi = requireVec3(obj, w, "max");
                return built(w, [&] { return box(lo, hi, radius, strength, k); });
            }
            default:
                break;
        }
        fail(w, "internal: not a skeletal primitive");
    }

    Tree implicitLeaf(Kind kind, const json& obj, const Where& w) const {
        ImplicitShape shape;
        switch (kind) {
            case Kind::Sphere:
                shape = ImplicitShape::sphere(requireVec3(obj, w, "center"),
                                              requireReal(obj, w, "radius"));
                break;
            case Kind::Cube:
                shape = ImplicitShape::cube(requireVec3(obj, w, "min"), requireVec3(obj, w, "max"));
                break;
            case Kind::Torus:
                shape = ImplicitShape::torus(requireReal(obj, w, "major"),
                                             requireReal(obj, w, "minor"));
                break;
            case Kind::Cylinder:
                shape = ImplicitShape::cylinder(requireReal(obj, w, "radius"));
                break;
            case Kind::Paraboloid:
                shape = ImplicitShape::paraboloid();
                break;
            case Kind::Hyperboloid:
                shape = ImplicitShape::hyperboloid();
                break;
            case Kind::Quadric:
                shape = ImplicitShape::quadric(
                    numbers<10>(require(obj, w, "coefficients"), w.key("coefficients"), false));
                break;
            case Kind::Superellipsoid: {
                std::array<Real, 2> e =
                    numbers<2>(require(obj, w, "exponents"), w.key("exponents"));
                shape = ImplicitShape::superellipsoid(e[0], e[1]);
                break;
            }
            case Kind::Supertoroid: {
                Real major = requireReal(obj, w, "major");
                Real minor = requireReal(obj, w, "minor");
                std::array<Real, 2> e =
                    numbers<2>(require(obj, w, "exponents"), w.key("exponents"));
                shape = ImplicitShape::supertoroid(major, minor, e[0], e[1]);
                break;
            }
            case Kind::Ratioquadric: {
                std::array<Real, 3> e =
                    numbers<3>(require(obj, w, "exponents"), w.key("exponents"));
                shape = ImplicitShape::ratioquadric(e[0], e[1], e[2]);
                break;
            }
            case Kind::Polynomial: {
                const json& terms = require(obj, w, "terms");
                Where wt = w.key("terms");
                array(terms, wt, "an array of terms [c, i, j, k]");
                std::vector<PolynomialTerm> list;
                list.reserve(terms.size());
                for (std::size_t t = 0; t < terms.size(); ++t) {
                    Where wi = wt.at(static_cast<std::int64_t>(t));
                    const json& term = terms[t];
                    array(term, wi, "a term [c, i, j, k]");
                    if (term.size() != 4) {
                        fail(wi, "must be [c, i, j, k] (4 numbers), got " +
                                     std::to_string(term.size()));
                    }
                    PolynomialTerm pt;
                    pt.c = real(term[0], wi.at(0), false);
                    int maxPower = m_limits.maxPolynomialPower;
                    pt.i = static_cast<int>(integer(term[1], wi.at(1), 0, maxPower));
                    pt.j = static_cast<int>(integer(term[2], wi.at(2), 0, maxPower));
                    pt.k = static_cast<int>(integer(term[3], wi.at(3), 0, maxPower));
                    list.push_back(pt);
                }
                shape = ImplicitShape::polynomial(std::move(list));
                break;
            }
            default:
                fail(w, "internal: not an implicit shape");
        }
        return built(w, [&] { return implicit(shape); });
    }

    /// worldFromChild of a transform node: matrix * translate * rotate * scale.
    Affine transformOf(const json& obj, const Where& w) const {
        Affine m = Affine::identity();
        bool any = false;
        auto compose = [&](const Affine& part, const char* field) {
            try {
                validateAffine(part, field);
            } catch (const InvalidArgument& e) {
                failBuilder(w, e);
            }
            m = any ? part * m : part;
            any = true;
        };
        if (const json* s = find(obj, "scale")) {
            Where ws = w.key("scale");
            Vec3 factors;
            if (s->is_number()) {
                factors = Vec3::Constant(real(*s, ws));
            } else if (s->is_array()) {
                factors = vec3(*s, ws);
            } else {
                fail(ws,
                     "must be a number or an array of 3 numbers, got " + detail::describeValue(*s));
            }
            compose(Affine::scaling(factors), "scale");
        }
        if (const json* r = find(obj, "rotate")) {
            Where wr = w.key("rotate");
            object(*r, wr, "an object {\"axis\": [x, y, z], \"degrees\": d}");
            checkKeys(*r, wr, {"axis", "degrees"}, "\"rotate\"", false);
            Vec3 axis = requireVec3(*r, wr, "axis");
            Real degrees = requireReal(*r, wr, "degrees");
            if (!(axis.norm() > 0)) fail(wr.key("axis"), "must not be the zero vector");
            compose(Affine::rotation(axis, degrees), "rotate");
        }
        if (const json* t = find(obj, "translate")) {
            compose(Affine::translation(vec3(*t, w.key("translate"))), "translate");
        }
        if (const json* mj = find(obj, "matrix")) {
            compose(matrix(*mj, w.key("matrix")), "matrix");
        }
        return m;
    }

    /// A 4x4 row-major affine matrix: 4 rows of 4 numbers (or 16 numbers), last row 0 0 0 1.
    Affine matrix(const json& v, const Where& w) const {
        array(v, w, "a 4x4 matrix (4 rows of 4 numbers)");
        std::array<std::array<Real, 4>, 4> rows{};
        if (v.size() == 16) {
            for (std::size_t i = 0; i < 16; ++i) {
                rows[i / 4][i % 4] = real(v[i], w.at(static_cast<std::int64_t>(i)));
            }
        } else if (v.size() == 4) {
            for (std::size_t i = 0; i < 4; ++i) {
                rows[i] = numbers<4>(v[i], w.at(static_cast<std::int64_t>(i)));
            }
        } else {
            fail(w, "must be a 4x4 matrix (4 rows of 4 numbers), got an array of " +
                        std::to_string(v.size()));
        }
        if (rows[3][0] != 0 || rows[3][1] != 0 || rows[3][2] != 0 || rows[3][3] != 1) {
            fail(v.size() == 4 ? w.at(3) : w, "the last row must be [0, 0, 0, 1] (an affine map)");
        }
        Affine a;
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j)
                a.A(i, j) = rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
            a.b[i] = rows[static_cast<std::size_t>(i)][3];
        }
        return a;
    }

    const KindInfo& kindOf(const json& obj, const Where& w) const {
        const json& t = require(obj, w, "type");
        const std::string& name = string(t, w.key("type"));
        for (const KindInfo& info : kindTable()) {
            if (name == info.name) return info;
        }
        std::vector<const char*> names;
        for (const KindInfo& info : kindTable()) names.push_back(info.name);
        fail(w.key("type"), "unknown node type \"" + name + "\"" + suggestion(name, names) +
                                "; expected one of " + joined(names));
    }

    void checkLimits(const Built& b, const Where& w) const {
        if (b.depth > m_limits.maxDepth) {
            fail(w, "nesting deeper than the limit of " + std::to_string(m_limits.maxDepth) +
                        " levels (refs followed)");
        }
        if (b.leaves > m_limits.maxExpandedLeaves) {
            fail(w, "expands to more than " + std::to_string(m_limits.maxExpandedLeaves) +
                        " leaves (each use of a definition counts)");
        }
        if (b.nodes > m_limits.maxExpandedNodes) {
            fail(w, "expands to more than " + std::to_string(m_limits.maxExpandedNodes) +
                        " nodes (each use of a definition counts)");
        }
    }

    /// Visits a node: leaves are built at once, operators schedule their children.
    void visit(const Frame& f, std::vector<Frame>& stack) {
        Where w{f.segment};
        const json& obj = object(*f.value, w, "a node object {\"type\": ...}");
        if (++m_nodeCount > m_limits.maxNodes) {
            fail(w, "more than " + std::to_string(m_limits.maxNodes) + " nodes in the file");
        }
        const KindInfo& info = kindOf(obj, w);
        Kind kind = info.kind;
        std::vector<const char*> keys = info.keys;
        if (isSkeletal(kind)) keys.insert(keys.end(), kSkeletalKeys.begin(), kSkeletalKeys.end());
        checkKeys(obj, w, keys, std::string("\"") + info.name + "\"", true);

        if (isSkeletal(kind) || isImplicit(kind)) {
            Built b;
            b.tree = isSkeletal(kind) ? skeletal(kind, obj, w) : implicitLeaf(kind, obj, w);
            b.leaves = b.nodes = b.depth = 1;
            m_results.push_back(std::move(b));
            return;
        }
        if (kind == Kind::Ref) {
            visitRef(obj, w, stack);
            return;
        }
        Frame finish = f;
        finish.step = Frame::Step::Finish;
        finish.kind = kind;
        finish.base = m_results.size();
        if (kind == Kind::Transform) {
            transformOf(obj, w);  // validate the parameters before descending
            stack.push_back(finish);
            Frame child;
            child.value = &require(obj, w, "child");
            child.segment = addSegment(f.segment, "child", -1);
            stack.push_back(child);
            return;
        }
        const json& children = require(obj, w, "children");
        Where wc = w.key("children");
        array(children, wc, "an array of nodes");
        if (kind == Kind::Difference && children.size() != 2) {
            fail(wc, "difference takes exactly 2 children [A, B], got " +
                         std::to_string(children.size()));
        }
        stack.push_back(finish);
        for (std::size_t i = children.size(); i-- > 0;) {
            Frame child;
            child.value = &children[i];
            child.segment = addSegment(f.segment, "children", static_cast<std::int64_t>(i));
            stack.push_back(child);
        }
    }

    void visitRef(const json& obj, const Where& w, std::vector<Frame>& stack) {
        const std::string& name = string(require(obj, w, "name"), w.key("name"));
        auto it = m_definitionIndex.find(name);
        if (it == m_definitionIndex.end()) {
            std::vector<std::string> names;
            for (const Definition& d : m_definitions) names.emplace_back(d.name);
            fail(w.key("name"), "unknown definition \"" + name + "\"" + suggestion(name, names));
        }
        Definition& def = m_definitions[it->second];
        if (def.color == Color::Black) {
            m_results.push_back(def.built);
            return;
        }
        if (def.color == Color::Grey) {
            // The grey definitions form the current chain; the cycle starts at this one
            std::string cycle;
            auto start = std::find(m_greyChain.begin(), m_greyChain.end(), it->second);
            for (auto c = start; c != m_greyChain.end(); ++c) {
                cycle += std::string(m_definitions[*c].name) + " -> ";
            }
            cycle += name;
            fail(w.key("name"), "cyclic reference: " + cycle);
        }
        scheduleDefinition(it->second, true, stack);
    }

    void scheduleDefinition(std::size_t index, bool pushResult, std::vector<Frame>& stack) {
        Definition& def = m_definitions[index];
        def.color = Color::Grey;
        m_greyChain.push_back(index);
        Frame finish;
        finish.step = Frame::Step::FinishDefinition;
        finish.index = index;
        finish.pushResult = pushResult;
        finish.segment = def.segment;
        stack.push_back(finish);
        Frame body;
        body.value = def.value;
        body.segment = def.segment;
        stack.push_back(body);
    }

    /// Builds an operator from its children's results.
    void finish(const Frame& f) {
        Where w{f.segment};
        Built b;
        b.nodes = 1;
        std::vector<Tree> children;
        children.reserve(m_results.size() - f.base);
        for (std::size_t i = f.base; i < m_results.size(); ++i) {
            Built& c = m_results[i];
            b.leaves = saturatingAdd(b.leaves, c.leaves);
            b.nodes = saturatingAdd(b.nodes, c.nodes);
            b.depth = std::max(b.depth, c.depth);
            children.push_back(std::move(c.tree));
        }
        b.depth += 1;
        m_results.resize(f.base);
        checkLimits(b, w);
        try {
            switch (f.kind) {
                case Kind::Sum:
                    b.tree = sum(std::move(children));
                    break;
                case Kind::Max:
                    b.tree = max(std::move(children));
                    break;
                case Kind::Min:
                    b.tree = min(std::move(children));
                    break;
                case Kind::Difference:
                    b.tree = difference(children[0], children[1]);
                    break;
                case Kind::Transform:
                    b.tree = transform(children[0], transformOf(*f.value, w));
                    break;
                default:
                    fail(w, "internal: not an operator");
            }
        } catch (const InvalidArgument& e) {
            failBuilder(w, e);
        }
        m_results.push_back(std::move(b));
    }

    void finishDefinition(const Frame& f) {
        Definition& def = m_definitions[f.index];
        Built b = std::move(m_results.back());
        m_results.pop_back();
        // A definition that is itself a ref stays the very node it names
        if (b.tree.node().name.empty()) b.tree = b.tree.named(std::string(def.name));
        def.built = b;
        def.color = Color::Black;
        m_greyChain.pop_back();
        if (f.pushResult) m_results.push_back(std::move(b));
    }

    /// Runs the frames on @p stack to completion.
    void run(std::vector<Frame>& stack) {
        while (!stack.empty()) {
            Frame f = stack.back();
            stack.pop_back();
            switch (f.step) {
                case Frame::Step::Visit:
                    visit(f, stack);
                    break;
                case Frame::Step::Finish:
                    finish(f);
                    break;
                case Frame::Step::FinishDefinition:
                    finishDefinition(f);
                    break;
            }
        }
    }

    // ---- scene-level objects

    Camera camera(const json& v, const Where& w) const {
        object(v, w);
        checkKeys(v, w, {"eye", "target", "up", "fov_deg"}, "\"camera\"", false);
        Camera cam;
        cam.eye = requireVec3(v, w, "eye");
        cam.target = requireVec3(v, w, "target");
        if (const json* up = find(v, "up")) cam.up = vec3(*up, w.key("up"));
        cam.fovDeg = optionalReal(v, w, "fov_deg", cam.fovDeg);
        if (!(cam.fovDeg > 0 && cam.fovDeg < 180)) {
            fail(w.key("fov_deg"), "must be in (0, 180) degrees, got " + formatReal(cam.fovDeg));
        }
        Vec3 view = cam.target - cam.eye;
        Real size = std::max(cam.eye.norm(), cam.target.norm());
        if (!(view.norm() > size * 1e-12)) {
            fail(w.key("target"), "must differ from the eye (the view direction is zero)");
        }
        if (!(cam.up.norm() > 0)) fail(w.key("up"), "must not be the zero vector");
        Real sine = view.normalized().cross(cam.up.normalized()).norm();
        if (!(sine > 1e-6)) fail(w.key("up"), "is parallel to the view direction");
        return cam;
    }

    Vec3 color(const json& v, const Where& w, Real hi) const {
        Vec3 c = vec3(v, w);
        for (int i = 0; i < 3; ++i) {
            if (!(c[i] >= 0 && c[i] <= hi)) {
                fail(w.at(i), "must be in [0, " + formatReal(hi) + "], got " + formatReal(c[i]));
            }
        }
        return c;
    }

    std::vector<Light> lights(const json& v, const Where& w) const {
        array(v, w, "an array of lights");
        constexpr std::size_t kMaxLights = 1024;
        if (v.size() > kMaxLights) {
            fail(w, "more than " + std::to_string(kMaxLights) + " lights");
        }
        std::vector<Light> out;
        for (std::size_t i = 0; i < v.size(); ++i) {
            Where wl = w.at(static_cast<std::int64_t>(i));
            const json& lj = object(v[i], wl);
            Light light;
            const std::string& type = string(require(lj, wl, "type"), wl.key("type"));
            if (type == "point") {
                light.type = LightType::Point;
                checkKeys(lj, wl, {"position", "intensity", "color"}, "a point light", true);
                light.position = requireVec3(lj, wl, "position");
            } else if (type == "directional") {
                light.type = LightType::Directional;
                checkKeys(lj, wl, {"direction", "intensity", "color"}, "a directional light", true);
                light.direction = requireVec3(lj, wl, "direction");
                if (!(light.direction.norm() > 0)) {
                    fail(wl.key("direction"), "must not be the zero vector");
                }
            } else {
                std::vector<const char*> types = {"point", "directional"};
                fail(wl.key("type"), "unknown light type \"" + type + "\"" +
                                         suggestion(type, types) +
                                         "; expected point or directional");
            }
            light.intensity = optionalReal(lj, wl, "intensity", 1);
            if (!(light.intensity >= 0)) {
                fail(wl.key("intensity"), "must be >= 0, got " + formatReal(light.intensity));
            }
            if (const json* c = find(lj, "color")) {
                light.color = color(*c, wl.key("color"), m_limits.maxMagnitude);
            }
            out.push_back(light);
        }
        return out;
    }

    ImageSettings image(const json& v, const Where& w) const {
        object(v, w);
        checkKeys(v, w, {"width", "height"}, "\"image\"", false);
        ImageSettings img;
        if (const json* x = find(v, "width")) {
            img.width = static_cast<int>(integer(*x, w.key("width"), 1, m_limits.maxImageSide));
        }
        if (const json* y = find(v, "height")) {
            img.height = static_cast<int>(integer(*y, w.key("height"), 1, m_limits.maxImageSide));
        }
        if (std::int64_t(img.width) * img.height > m_limits.maxImagePixels) {
            fail(w, "width x height = " + std::to_string(std::int64_t(img.width) * img.height) +
                        " pixels exceeds the limit " + std::to_string(m_limits.maxImagePixels));
        }
        return img;
    }

    Material material(const json& v, const Where& w) const {
        object(v, w);
        checkKeys(v, w, {"color", "specular", "shininess"}, "\"material\"", false);
        Material m;
        if (const json* c = find(v, "color")) m.color = color(*c, w.key("color"), 1);
        m.specular = optionalReal(v, w, "specular", m.specular);
        if (!(m.specular >= 0 && m.specular <= 1)) {
            fail(w.key("specular"), "must be in [0, 1], got " + formatReal(m.specular));
        }
        m.shininess = optionalReal(v, w, "shininess", m.shininess);
        if (!(m.shininess > 0 && m.shininess <= 10000)) {
            fail(w.key("shininess"), "must be in (0, 10000], got " + formatReal(m.shininess));
        }
        return m;
    }

    // ---- the document

    Scene readDocument(const json& doc) {
        Where top;
        object(doc, top, "a JSON object (the scene)");
        checkKeys(doc, top,
                  {"version", "iso", "cutoff", "definitions", "root", "camera", "lights", "image",
                   "material"},
                  "the scene", false);
        Scene scene;
        if (const json* v = find(doc, "version")) {
            if (!v->is_number() || v->get<Real>() != 1) {
                fail(top.key("version"), "must be 1, got " + detail::describeValue(*v));
            }
        }
        scene.params.iso = optionalReal(doc, top, "iso", scene.params.iso);
        if (const json* c = find(doc, "cutoff")) {
            Real cutoff = real(*c, top.key("cutoff"));
            if (!(cutoff > 0 && cutoff < 1)) {
                fail(top.key("cutoff"), "must be in (0, 1), got " + formatReal(cutoff));
            }
            scene.params.cutoff = cutoff;
        }
        const json& root = require(doc, top, "root");
        if (const json* c = find(doc, "camera")) scene.camera = camera(*c, top.key("camera"));
        if (const json* l = find(doc, "lights")) scene.lights = lights(*l, top.key("lights"));
        if (const json* i = find(doc, "image")) scene.image = image(*i, top.key("image"));
        if (const json* m = find(doc, "material"))
            scene.material = material(*m, top.key("material"));

        // Definitions, each built once (refs among them resolved on demand)
        if (const json* defs = find(doc, "definitions")) {
            object(*defs, top.key("definitions"), "an object {name: node}");
            std::int64_t defsSegment = addSegment(-1, "definitions", -1);
            m_definitions.reserve(defs->size());
            for (json::const_iterator it = defs->begin(); it != defs->end(); ++it) {
                Definition d;
                d.name = it.key();
                d.value = &*it;
                d.segment = addSegment(defsSegment, d.name, -1);
                m_definitionIndex.emplace(d.name, m_definitions.size());
                m_definitions.push_back(d);
            }
            std::vector<Frame> stack;
            for (std::size_t i = 0; i < m_definitions.size(); ++i) {
                if (m_definitions[i].color != Color::White) continue;
                scheduleDefinition(i, false, stack);
                run(stack);
            }
            for (const Definition& d : m_definitions) {
                scene.definitions.emplace_back(std::string(d.name), d.built.tree);
            }
        }

        std::vector<Frame> stack;
        Frame rootFrame;
        rootFrame.value = &root;
        rootFrame.segment = addSegment(-1, "root", -1);
        stack.push_back(rootFrame);
        run(stack);
        scene.root = std::move(m_results.back().tree);
        m_results.clear();
        return scene;
    }

    std::string m_file;
    SceneLimits m_limits;
    std::vector<Segment> m_segments;
    std::vector<Definition> m_definitions;
    std::unordered_map<std::string_view, std::size_t> m_definitionIndex;
    std::vector<std::size_t> m_greyChain;
    std::vector<Built> m_results;
    std::uint64_t m_nodeCount = 0;
};

}  // namespace

Scene parseScene(const std::string& text, const std::string& name, const SceneLimits& limits) {
    SceneReader reader(name, limits);
    return reader.read(text);
}

Scene loadScene(const std::string& path, const SceneLimits& limits) {
    std::string name = path == "-" ? "<stdin>" : path, text;
    try {
        text = path == "-" ? readStream(stdin, name, limits.maxFileBytes)
                           : readFile(path, limits.maxFileBytes);
    } catch (const IoError& e) {
        throw SceneError(name, "", e.reason());
    }
    return parseScene(text, name, limits);
}

}  // namespace blobtree
