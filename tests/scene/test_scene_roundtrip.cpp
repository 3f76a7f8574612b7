// Writing and reading back: load -> write -> load gives the same field (bit for bit), the same
// sharing, and writing is a fixed point; for the example scenes and random generated scenes.

#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>
#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <random>
#include <string>
#include <vector>

#include "support/random.h"

using namespace blobtree;

namespace {

using testing::Rng;
using testing::uniform;
using testing::uniformInt;

Vec3 randomVec(Rng& rng, Real r) {
    return Vec3(uniform(rng, -r, r), uniform(rng, -r, r), uniform(rng, -r, r));
}

Vec3 randomUnit(Rng& rng) {
    while (true) {
        Vec3 v = randomVec(rng, 1);
        Real n = v.norm();
        if (n > 0.1 && n < 1) return v / n;
    }
}

KernelSpec randomKernel(Rng& rng) {
    switch (uniformInt(rng, 0, 4)) {
        case 0:
            return KernelSpec::wyvill();
        case 1:
            return KernelSpec::poly(uniformInt(rng, 1, 8));
        case 2:
            return KernelSpec::metaball();
        case 3:
            return KernelSpec::blinn(uniform(rng, 0.5, 6));
        default:
            return KernelSpec::inverseSquare();
    }
}

Tree randomPrimitive(Rng& rng) {
    Real radius = uniform(rng, 0.3, 1.5);
    Real strength = uniform(rng, 0.2, 1.5) * (uniformInt(rng, 0, 5) == 0 ? -1 : 1);
    KernelSpec k = randomKernel(rng);
    Vec3 c = randomVec(rng, 1.5);
    switch (uniformInt(rng, 0, 5)) {
        case 0:
            return point(c, radius, strength, k);
        case 1:
            return segment(c, c + randomVec(rng, 1) + Vec3(0.2, 0, 0), radius, strength, k);
        case 2: {
            Vec3 u = randomUnit(rng);
            Vec3 v = u.cross(randomUnit(rng)).normalized();
            return triangle(c, c + 0.8 * u, c + 0.8 * v, radius, strength, k);
        }
        case 3: {
            // A convex polygon in a random plane
            Vec3 n = randomUnit(rng);
            Vec3 u = n.cross(Vec3(0.3, 0.5, 0.7)).normalized();
            Vec3 v = n.cross(u);
            int count = uniformInt(rng, 3, 7);
            std::vector<Vec3> pts;
            for (int i = 0; i < count; ++i) {
                Real t = 2 * kPi * i / count;
                pts.push_back(c + 0.7 * std::cos(t) * u + 0.7 * std::sin(t) * v);
            }
            return polygon(pts, radius, strength, k);
        }
        case 4:
            return circle(c, randomUnit(rng) * uniform(rng, 0.5, 2), uniform(rng, 0.3, 1), radius,
                          strength, k);
        default: {
            Vec3 lo = c, hi = c + Vec3(uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1));
            return box(lo, hi, radius, strength, k);
        }
    }
}

Tree randomShape(Rng& rng) {
    switch (uniformInt(rng, 0, 10)) {
        case 0:
            return implicit(ImplicitShape::sphere(randomVec(rng, 1), uniform(rng, 0.3, 1.5)));
        case 1: {
            Vec3 lo = randomVec(rng, 1);
            return implicit(ImplicitShape::cube(lo, lo + Vec3(0.5, 0.7, 0.9)));
        }
        case 2:
            return implicit(ImplicitShape::torus(uniform(rng, 0.8, 1.5), uniform(rng, 0.1, 0.5)));
        case 3:
            return implicit(ImplicitShape::cylinder(uniform(rng, 0.2, 1)));
        case 4:
            return implicit(ImplicitShape::paraboloid());
        case 5:
            return implicit(ImplicitShape::hyperboloid());
        case 6: {
            std::array<Real, 10> q{};
            for (Real& x : q) x = uniform(rng, -1, 1);
            return implicit(ImplicitShape::quadric(q));
        }
        case 7:
            return implicit(
                ImplicitShape::superellipsoid(uniform(rng, 0.2, 3), uniform(rng, 0.2, 3)));
        case 8:
            return implicit(ImplicitShape::supertoroid(uniform(rng, 1, 2), uniform(rng, 0.2, 0.5),
                                                       uniform(rng, 0.3, 2), uniform(rng, 0.3, 2)));
        case 9:
            return implicit(ImplicitShape::ratioquadric(uniform(rng, 0.1, 1), uniform(rng, 0.1, 1),
                                                        uniform(rng, 0.1, 1)));
        default: {
            std::vector<PolynomialTerm> terms;
            int n = uniformInt(rng, 2, 6);
            for (int i = 0; i < n; ++i) {
                terms.push_back(PolynomialTerm{uniform(rng, -2, 2), uniformInt(rng, 0, 4),
                                               uniformInt(rng, 0, 4), uniformInt(rng, 0, 4)});
            }
            terms.push_back(PolynomialTerm{1, 2, 0, 0});
            return implicit(ImplicitShape::polynomial(terms));
        }
    }
}

Affine randomAffine(Rng& rng) {
    if (uniformInt(rng, 0, 2) == 0) {
        Mat3 a = Mat3::Identity();
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) a(i, j) += uniform(rng, -0.4, 0.4);
        }
        return Affine{a, randomVec(rng, 1)};
    }
    return Affine::translation(randomVec(rng, 1)) *
           Affine::rotation(randomUnit(rng), uniform(rng, -180, 180)) *
           Affine::scaling(Vec3(uniform(rng, 0.5, 2), uniform(rng, 0.5, 2), uniform(rng, 0.5, 2)));
}

/// A random DAG: operators pick children among fresh subtrees and earlier ones (sharing).
Tree randomTree(Rng& rng, int depth, std::vector<Tree>& pool) {
    if (!pool.empty() && uniformInt(rng, 0, 4) == 0)
        return pool[static_cast<std::size_t>(
            uniformInt(rng, 0, static_cast<int>(pool.size()) - 1))];
    Tree t;
    int choice = depth <= 0 ? uniformInt(rng, 0, 1) : uniformInt(rng, 0, 6);
    switch (choice) {
        case 0:
            t = randomPrimitive(rng);
            break;
        case 1:
            t = uniformInt(rng, 0, 3) == 0 ? randomShape(rng) : randomPrimitive(rng);
            break;
        case 2:
        case 3:
        case 4: {
            std::vector<Tree> children;
            int n = uniformInt(rng, 1, 4);
            for (int i = 0; i < n; ++i) children.push_back(randomTree(rng, depth - 1, pool));
            t = choice == 2 ? sum(children) : choice == 3 ? max(children) : min(children);
            break;
        }
        case 5:
            t = difference(randomTree(rng, depth - 1, pool), randomTree(rng, depth - 1, pool));
            break;
        default:
            t = transform(randomTree(rng, depth - 1, pool), randomAffine(rng));
            break;
    }
    pool.push_back(t);
    return t;
}

/// The fields of @p a and @p b agree bit for bit (values and gradients) at @p n random points.
void requireSameField(const Scene& a, const Scene& b, std::uint64_t seed, int n = 300) {
    Program pa = compile(a.root, a.params), pb = compile(b.root, b.params);
    Evaluator ea(pa), eb(pb);
    Rng rng(seed);
    AABB box = pa.bounds().isFinite() ? pa.bounds().inflated(0.5)
                                      : AABB(Vec3::Constant(-3), Vec3::Constant(3));
    int mismatches = 0;
    for (int i = 0; i < n; ++i) {
        Vec3 p(uniform(rng, box.lo.x(), box.hi.x()), uniform(rng, box.lo.y(), box.hi.y()),
               uniform(rng, box.lo.z(), box.hi.z()));
        Vec3 ga, gb;
        Real va = ea.valueAndGradient(p, ga), vb = eb.valueAndGradient(p, gb);
        bool same = (va == vb || (std::isnan(va) && std::isnan(vb))) && ga == gb;
        if (!same && mismatches++ < 3) {
            INFO("seed " << seed << " point " << p.transpose() << ": " << va << " vs " << vb);
            CHECK(same);
        }
    }
    CHECK(mismatches == 0);
}

void requireSameStructure(const Tree& a, const Tree& b) {
    TreeInfo ia = describe(a), ib = describe(b);
    CHECK(ia.uniqueNodes == ib.uniqueNodes);
    CHECK(ia.expandedNodes == ib.expandedNodes);
    CHECK(ia.sharedNodes == ib.sharedNodes);
    CHECK(ia.depth == ib.depth);
    CHECK(ia.counts == ib.counts);
}

std::vector<std::string> exampleScenes() {
    std::string dir = std::string(BLOBTREE_TEST_SOURCE_DIR) + "/examples/scenes";
    std::vector<std::string> files;
    if (DIR* d = ::opendir(dir.c_str())) {
        while (dirent* e = ::readdir(d)) {
            std::string name = e->d_name;
            if (name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0)
                files.push_back(dir + "/" + name);
        }
        ::closedir(d);
    }
    std::sort(files.begin(), files.end());
    return files;
}

}  // namespace

TEST_CASE("round trip: every example scene", "[scene][roundtrip]") {
    std::vector<std::string> files = exampleScenes();
    REQUIRE(files.size() >= 4);
    for (const std::string& file : files) {
        INFO(file);
        Scene first = loadScene(file);
        std::string text = writeScene(first);
        Scene second = parseScene(text, file + " (written)");
        requireSameStructure(first.root, second.root);
        requireSameField(first, second, 1234);
        CHECK(writeScene(second) == text);
        CHECK(second.params.iso == first.params.iso);
        CHECK(second.params.cutoff == first.params.cutoff);
        CHECK(second.camera.has_value() == first.camera.has_value());
        CHECK(second.lights.size() == first.lights.size());
        CHECK(second.definitions.size() == first.definitions.size());
    }
}

TEST_CASE("round trip: random scenes keep field and sharing", "[scene][roundtrip]") {
    for (std::uint64_t seed = 1; seed <= 60; ++seed) {
        Rng rng(seed);
        std::vector<Tree> pool;
        Scene scene;
        scene.params.iso = uniform(rng, 0.1, 0.9);
        scene.params.cutoff = std::pow(10.0, uniform(rng, -8, -2));
        scene.root = randomTree(rng, 5, pool);
        if (seed % 3 == 0) {
            scene.camera = Camera{Vec3(uniform(rng, 1, 5), 2, 7), Vec3::Zero(), Vec3::UnitY(), 35};
            scene.lights.push_back(Light{LightType::Directional, Vec3::Zero(), Vec3(-1, -1, -1),
                                         0.7, Vec3(1, 1, 0.9)});
            scene.image = ImageSettings{320, 200};
        }
        INFO("seed " << seed);
        std::string text = writeScene(scene);
        Scene first = parseScene(text, "random.json");
        requireSameStructure(scene.root, first.root);
        std::string text2 = writeScene(first);
        Scene second = parseScene(text2, "random2.json");
        requireSameStructure(first.root, second.root);
        requireSameField(first, second, seed);
        CHECK(writeScene(second) == text2);
        CHECK(first.params.iso == scene.params.iso);
        CHECK(first.params.cutoff == scene.params.cutoff);

        // The API tree and the loaded one: the same field up to the rounding of renormalised
        // circle normals and recomputed inverses
        Program pa = compile(scene.root, scene.params), pb = compile(first.root, first.params);
        Evaluator ea(pa), eb(pb);
        Rng prng(seed * 7);
        for (int i = 0; i < 100; ++i) {
            Vec3 p = randomVec(prng, 3);
            Real va = ea.value(p), vb = eb.value(p);
            CHECK(std::fabs(va - vb) <= 1e-12 * (1 + std::fabs(va)));
        }
    }
}

TEST_CASE("round trip: shared nodes are written once and named", "[scene][roundtrip]") {
    Tree leg = segment(Vec3(0, 0, 0), Vec3(0, -1, 0), 0.3).named("leg");
    Tree blob = point(Vec3(0, 0, 0), 1);
    Tree root = sum({leg, leg.translated(Vec3(1, 0, 0)), blob, blob, max({blob})});
    Scene scene;
    scene.root = root;
    std::string text = writeScene(scene);
    CHECK(text.find("\"leg\": {\"type\": \"segment\"") != std::string::npos);
    CHECK(text.find("\"point_1\": {\"type\": \"point\"") != std::string::npos);
    Scene loaded = parseScene(text, "shared.json");
    REQUIRE(loaded.definitions.size() == 2);
    requireSameStructure(root, loaded.root);
    CHECK(describe(loaded.root).sharedNodes == 2);
    REQUIRE(loaded.root.children().size() == 5);
    CHECK(loaded.root.children()[2].id() == loaded.root.children()[3].id());
    CHECK(loaded.root.children()[4].children()[0].id() == loaded.root.children()[2].id());
}

TEST_CASE("round trip: definitions of the scene are kept, even unused", "[scene][roundtrip]") {
    Scene s = parseScene(R"({"definitions": {
        "unused": {"type": "torus", "major": 1, "minor": 0.2},
        "b": {"type": "ref", "name": "a"},
        "a": {"type": "point", "center": [0,0,0], "radius": 1}},
        "root": {"type": "ref", "name": "b"}})",
                         "defs.json");
    std::string text = writeScene(s);
    Scene t = parseScene(text, "defs2.json");
    REQUIRE(t.definitions.size() == 3);
    CHECK(t.definitions[0].first == "a");
    CHECK(t.definitions[1].first == "b");
    CHECK(t.definitions[2].first == "unused");
    CHECK(t.definitions[0].second.id() == t.definitions[1].second.id());
    CHECK(t.root.id() == t.definitions[0].second.id());
    CHECK(writeScene(t) == text);
}

TEST_CASE("round trip: numbers are exact", "[scene][roundtrip]") {
    Scene scene;
    scene.params.iso = 0.1 + 0.2;  // 0.30000000000000004
    Real awkward[] = {1.0 / 3.0, -0.0, 5e-324, 1e14, std::nextafter(1.0, 2.0), -123456.78901234567};
    std::vector<Tree> children;
    for (Real x : awkward) children.push_back(point(Vec3(x, -x, 2 * x), 1.0 / 7.0, 0.1 + x));
    scene.root = sum(children);
    Scene back = parseScene(writeScene(scene), "n.json");
    CHECK(back.params.iso == scene.params.iso);
    for (std::size_t i = 0; i < children.size(); ++i) {
        const Primitive& p = back.root.children()[i].node().primitive();
        Vec3 c = std::get<PointSkeleton>(p.skeleton).center;
        CHECK(c == Vec3(awkward[i], -awkward[i], 2 * awkward[i]));
        CHECK(std::signbit(c.x()) == std::signbit(awkward[i]));
        CHECK(p.radius == 1.0 / 7.0);
        CHECK(p.strength == 0.1 + awkward[i]);
    }
}

TEST_CASE("saveScene writes a file that loads", "[scene][roundtrip]") {
    std::string dir = "/tmp/blobtree_save_XXXXXX";
    REQUIRE(::mkdtemp(dir.data()));
    Scene scene;
    scene.root = point(Vec3(1, 2, 3), 1);
    std::string path = dir + "/out.json";
    saveScene(scene, path);
    Scene back = loadScene(path);
    CHECK(std::get<PointSkeleton>(back.root.node().primitive().skeleton).center == Vec3(1, 2, 3));
    CHECK_THROWS_AS(saveScene(scene, dir + "/no/such/dir/out.json"), std::runtime_error);
    std::remove(path.c_str());
    ::rmdir(dir.c_str());
}
