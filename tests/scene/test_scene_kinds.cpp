// Every leaf kind of the list of kinds (fields/leaf_kinds.h) in a scene: written and read back
// to the same parameters, and refused with a key its parameters() does not name. The kinds
// are iterated, so a new kind is covered without changing this file.

#include <blobtree/scene/scene.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

using namespace blobtree;

namespace {

/// A parameters() visitor that fills a leaf with valid parameters of every shape of
/// parameter: increasing points (box and cube corners in order, distinct segment ends, a
/// non-zero normal), points on a circle (a triangle, a convex polygon in a tilted plane),
/// positive numbers and number arrays in (0, 1] (radii, exponents, coefficients of a
/// non-constant quadric), and the terms of the unit sphere x^2 + y^2 + z^2 - 1.
/// The values are not round in binary, to see that they are written exactly.
struct SampleFiller {
    int counter = 0;

    Vec3 next() {
        Real k = ++counter;
        return Vec3(0.1, 0.2, 0.3) / 3.0 + k * Vec3(0.5, 0.25, 0.125);
    }
    /// The i-th of @p n points on a circle in the plane normal to (1, 2, 3).
    static Vec3 onCircle(std::size_t i, std::size_t n) {
        Vec3 normal = Vec3(1, 2, 3).normalized();
        Vec3 u = normal.cross(Vec3::UnitX()).normalized();
        Vec3 v = normal.cross(u);
        Real t = 2 * kPi * static_cast<Real>(i) / static_cast<Real>(n);
        return Vec3(0.3, -0.2, 0.1) + 0.7 * (std::cos(t) * u + std::sin(t) * v);
    }

    void point(const char*, Vec3& p) { p = next(); }
    void points(const char*, std::initializer_list<Vec3*> ps) {
        std::size_t i = 0;
        for (Vec3* p : ps) *p = onCircle(i++, ps.size());
    }
    void pointList(const char*, std::vector<Vec3>& ps, std::size_t minCount) {
        std::size_t n = std::max<std::size_t>(minCount, 3) + 2;
        ps.clear();
        for (std::size_t i = 0; i < n; ++i) ps.push_back(onCircle(i, n));
    }
    void number(const char*, Real& x) { x = 0.4 + ++counter / 7.0; }
    void numbers(const char*, Real* first, std::size_t count) {
        for (std::size_t i = 0; i < count; ++i)
            first[i] = (1 + static_cast<Real>(i)) / static_cast<Real>(count + 1) + 1.0 / 49;
    }
    void coefficients(const char* name, Real* first, std::size_t count) { numbers(name, first, count); }
    void terms(const char*, std::vector<PolynomialTerm>& ts) {
        ts = {{1, 2, 0, 0}, {1, 0, 2, 0}, {1, 0, 0, 2}, {-1, 0, 0, 0}};
    }
};

/// A parameters() visitor that records each parameter's name and values (coordinates,
/// numbers, and a term's coefficient and powers), to compare two leaves.
struct Recorder {
    std::vector<std::string> names;
    std::vector<std::vector<Real>> values;

    std::vector<Real>& add(const char* name) {
        names.emplace_back(name);
        values.emplace_back();
        return values.back();
    }
    static void append(std::vector<Real>& out, const Vec3& p) {
        out.insert(out.end(), {p.x(), p.y(), p.z()});
    }

    void point(const char* name, const Vec3& p) { append(add(name), p); }
    void points(const char* name, std::initializer_list<const Vec3*> ps) {
        std::vector<Real>& out = add(name);
        for (const Vec3* p : ps) append(out, *p);
    }
    void pointList(const char* name, const std::vector<Vec3>& ps, std::size_t) {
        std::vector<Real>& out = add(name);
        for (const Vec3& p : ps) append(out, p);
    }
    void number(const char* name, Real x) { add(name).push_back(x); }
    void numbers(const char* name, const Real* first, std::size_t count) {
        add(name).assign(first, first + count);
    }
    void coefficients(const char* name, const Real* first, std::size_t count) {
        numbers(name, first, count);
    }
    void terms(const char* name, const std::vector<PolynomialTerm>& ts) {
        std::vector<Real>& out = add(name);
        for (const PolynomialTerm& t : ts)
            out.insert(out.end(), {t.c, Real(t.i), Real(t.j), Real(t.k)});
    }
};

template <typename S>
Recorder recorded(const S& s) {
    Recorder r;
    S::parameters(s, r);
    return r;
}

/// The scene @p text with the member @p key set to @p value on the root's object.
std::string withRootKey(const std::string& text, const std::string& key,
                        const nlohmann::json& value) {
    nlohmann::json doc = nlohmann::json::parse(text);
    doc["root"][key] = value;
    return doc.dump();
}

/// The scene refuses @p text with @p path and a reason containing @p reason.
void requireRefused(const std::string& text, const std::string& path, const std::string& reason) {
    try {
        parseScene(text, "kinds.json");
        FAIL("the scene was accepted: " << text);
    } catch (const SceneError& e) {
        INFO(e.what());
        CHECK(e.path() == path);
        CHECK(e.reason().find(reason) != std::string::npos);
    }
}

/// A leaf of the kind named @p name with the parameters @p params (as recorded from it):
/// refused with an unknown key naming its path and listing the parameters as allowed; and,
/// with every parameter a string, refused at the first parameter in the format's order.
void requireStrictKeys(const std::string& text, const std::string& name, const Recorder& params,
                       bool skeletal) {
    std::string allowed = "allowed: type";
    for (const std::string& p : params.names) allowed += ", " + p;
    if (skeletal) allowed += ", radius, strength, kernel, exponent, blobbiness";
    requireRefused(withRootKey(text, "extra_key", 1), "root.extra_key",
                   "unknown key for \"" + name + "\"");
    requireRefused(withRootKey(text, "extra_key", 1), "root.extra_key", allowed);
    if (params.names.empty()) return;
    nlohmann::json doc = nlohmann::json::parse(text);
    for (const std::string& p : params.names) doc["root"][p] = "x";
    requireRefused(doc.dump(), "root." + params.names.front(), "must be");
}

}  // namespace

TEST_CASE("every skeleton kind round-trips and refuses unknown keys", "[scene][kinds]") {
    std::size_t seen = 0;
    forEachSkeletonType([&](auto tag) {
        using S = typename decltype(tag)::type;
        SkeletonType type = skeletonTypeOf<S>;
        const char* name = skeletonName(type);
        INFO("skeleton " << name);
        ++seen;
        S skeleton{};
        SampleFiller filler;
        S::parameters(skeleton, filler);
        // Kernels with parameters of their own, in turn
        KernelSpec kernel =
            static_cast<std::size_t>(type) % 2 ? KernelSpec::poly(5) : KernelSpec::blinn(1.0 / 3);
        Scene scene;
        scene.root = primitive(Primitive{skeleton, 1.0 / 3, -0.7, kernel});
        const Primitive& original = scene.root.node().primitive();
        std::string text = writeScene(scene);
        Scene back = parseScene(text, "kinds.json");
        REQUIRE(back.root.node().type == NodeType::Primitive);
        const Primitive& read = back.root.node().primitive();
        REQUIRE(read.skeletonType() == type);
        Recorder want = recorded(std::get<S>(original.skeleton));
        Recorder got = recorded(std::get<S>(read.skeleton));
        CHECK(got.names == want.names);
        CHECK(got.values == want.values);
        CHECK(read.radius == original.radius);
        CHECK(read.strength == original.strength);
        CHECK(read.kernel.type == original.kernel.type);
        CHECK(read.kernel.exponent == original.kernel.exponent);
        CHECK(read.kernel.blobbiness == original.kernel.blobbiness);
        CHECK(writeScene(back) == text);
        requireStrictKeys(text, name, want, true);
    });
    CHECK(seen == kSkeletonTypeCount);
}

TEST_CASE("every shape kind round-trips and refuses unknown keys", "[scene][kinds]") {
    for (std::size_t i = 0; i < kShapeTypeCount; ++i) {
        ShapeType type = static_cast<ShapeType>(i);
        const char* name = shapeName(type);
        INFO("shape " << name);
        ImplicitShape shape;
        shape.type = type;
        SampleFiller filler;
        ImplicitShape::parameters(shape, filler);
        Scene scene;
        scene.root = implicit(shape);
        std::string text = writeScene(scene);
        Scene back = parseScene(text, "kinds.json");
        REQUIRE(back.root.node().type == NodeType::Implicit);
        const ImplicitShape& read = back.root.node().shape();
        REQUIRE(read.type == type);
        Recorder want = recorded(shape);
        Recorder got = recorded(read);
        CHECK(got.names == want.names);
        CHECK(got.values == want.values);
        CHECK(writeScene(back) == text);
        requireStrictKeys(text, name, want, false);
    }
}

TEST_CASE("a shape read from a scene is the one its ImplicitShape constructor makes",
          "[scene][kinds]") {
    // The reader fills a default shape of the type; every member must then agree with the
    // named constructor's shape, including those the type does not read.
    auto same = [](const ImplicitShape& a, const ImplicitShape& b) {
        bool terms = a.terms.size() == b.terms.size();
        for (std::size_t i = 0; terms && i < a.terms.size(); ++i) {
            terms = a.terms[i].c == b.terms[i].c && a.terms[i].i == b.terms[i].i &&
                    a.terms[i].j == b.terms[i].j && a.terms[i].k == b.terms[i].k;
        }
        return a.type == b.type && a.center == b.center && a.radius == b.radius && a.lo == b.lo &&
               a.hi == b.hi && a.major == b.major && a.minor == b.minor &&
               a.coefficients == b.coefficients && a.exponents == b.exponents && terms;
    };
    for (std::size_t i = 0; i < kShapeTypeCount; ++i) {
        ShapeType type = static_cast<ShapeType>(i);
        INFO("shape " << shapeName(type));
        std::string leaf;
        ImplicitShape made;
        switch (type) {
            case ShapeType::Sphere:
                leaf = R"("center": [1, 2, 3], "radius": 0.5)";
                made = ImplicitShape::sphere(Vec3(1, 2, 3), 0.5);
                break;
            case ShapeType::Cube:
                leaf = R"("min": [-1, -2, -3], "max": [1, 2, 3])";
                made = ImplicitShape::cube(Vec3(-1, -2, -3), Vec3(1, 2, 3));
                break;
            case ShapeType::Torus:
                leaf = R"("major": 2, "minor": 0.5)";
                made = ImplicitShape::torus(2, 0.5);
                break;
            case ShapeType::Cylinder:
                leaf = R"("radius": 0.75)";
                made = ImplicitShape::cylinder(0.75);
                break;
            case ShapeType::Paraboloid:
                made = ImplicitShape::paraboloid();
                break;
            case ShapeType::Hyperboloid:
                made = ImplicitShape::hyperboloid();
                break;
            case ShapeType::Quadric:
                leaf = R"("coefficients": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10])";
                made = ImplicitShape::quadric({1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
                break;
            case ShapeType::Superellipsoid:
                leaf = R"("exponents": [0.5, 2])";
                made = ImplicitShape::superellipsoid(0.5, 2);
                break;
            case ShapeType::Supertoroid:
                leaf = R"("major": 2, "minor": 0.5, "exponents": [0.5, 2])";
                made = ImplicitShape::supertoroid(2, 0.5, 0.5, 2);
                break;
            case ShapeType::Ratioquadric:
                leaf = R"("exponents": [0.25, 0.5, 0.75])";
                made = ImplicitShape::ratioquadric(0.25, 0.5, 0.75);
                break;
            case ShapeType::Polynomial:
                leaf = R"("terms": [[1, 2, 0, 0], [-1, 0, 0, 0]])";
                made = ImplicitShape::polynomial({{1, 2, 0, 0}, {-1, 0, 0, 0}});
                break;
        }
        std::string text = std::string(R"({"root": {"type": ")") + shapeName(type) + "\"" +
                           (leaf.empty() ? "" : ", " + leaf) + "}}";
        Scene scene = parseScene(text, "shape.json");
        CHECK(same(scene.root.node().shape(), made));
    }
}
