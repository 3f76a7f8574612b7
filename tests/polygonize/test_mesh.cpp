// IndexedMesh topology and measures on hand-made meshes, and the triangle BVH against brute
// force.

#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/mesh_bvh.h>
#include <blobtree/raymarch/triangle.h>

#include <catch2/catch.hpp>

#include <random>

#include "support/random.h"

using namespace blobtree;

namespace {

/// Regular-ish tetrahedron with outward faces; volume 1/6 of the unit corner.
IndexedMesh tetrahedron(const Vec3& o = Vec3::Zero()) {
    IndexedMesh m;
    m.points = {o, o + Vec3(1, 0, 0), o + Vec3(0, 1, 0), o + Vec3(0, 0, 1)};
    m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    return m;
}

/// Unit cube [0,1]^3 as 12 outward triangles.
IndexedMesh cube() {
    IndexedMesh m;
    for (int i = 0; i < 8; ++i) m.points.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({std::uint32_t(q[0]), std::uint32_t(q[1]), std::uint32_t(q[2])});
        m.triangles.push_back({std::uint32_t(q[0]), std::uint32_t(q[2]), std::uint32_t(q[3])});
    }
    return m;
}

}  // namespace

TEST_CASE("mesh topology of closed and broken meshes", "[mesh]") {
    SECTION("closed tetrahedron and cube") {
        MeshTopology t = analyzeMesh(tetrahedron());
        CHECK(t.vertices == 4);
        CHECK(t.edges == 6);
        CHECK(t.triangles == 4);
        CHECK(t.eulerCharacteristic == 2);
        CHECK(t.closedManifold());
        CHECK(t.genus() == 0);
        CHECK(t.components == 1);
        CHECK(t.volume == Approx(1.0 / 6).epsilon(1e-15));
        MeshTopology c = analyzeMesh(cube());
        CHECK(c.closedManifold());
        CHECK(c.eulerCharacteristic == 2);
        CHECK(c.volume == Approx(1.0).epsilon(1e-15));
        CHECK(c.area == Approx(6.0).epsilon(1e-15));
    }
    SECTION("a missing face leaves three boundary edges") {
        IndexedMesh m = tetrahedron();
        m.triangles.pop_back();
        MeshTopology t = analyzeMesh(m);
        CHECK(t.boundaryEdges == 3);
        CHECK(!t.closedManifold());
        CHECK(t.eulerCharacteristic == 1);
        CHECK(t.genus() == -1);
    }
    SECTION("a third face on an edge makes it non-manifold") {
        IndexedMesh m = tetrahedron();
        m.points.emplace_back(1, 1, -1);
        m.triangles.push_back({0, 1, 4});
        MeshTopology t = analyzeMesh(m);
        CHECK(t.nonManifoldEdges == 1);
        CHECK(t.boundaryEdges == 2);
    }
    SECTION("a flipped face is misoriented on its three edges; flipping all negates the volume") {
        IndexedMesh m = tetrahedron();
        std::swap(m.triangles[0][1], m.triangles[0][2]);
        CHECK(analyzeMesh(m).misorientedEdges == 3);
        IndexedMesh f = tetrahedron();
        flipOrientation(f);
        MeshTopology t = analyzeMesh(f);
        CHECK(t.misorientedEdges == 0);
        CHECK(t.volume == Approx(-1.0 / 6).epsilon(1e-15));
    }
    SECTION("two tetrahedra sharing one vertex: a non-manifold vertex") {
        // The second is the first reflected through the shared vertex (the origin); the
        // reflection reverses orientation, so each face's winding is swapped back
        IndexedMesh a = tetrahedron();
        IndexedMesh m = a;
        for (int k = 1; k < 4; ++k) m.points.push_back(-a.points[std::size_t(k)]);
        for (const MeshTriangle& t : a.triangles) {
            MeshTriangle r;
            for (int k = 0; k < 3; ++k) {
                std::uint32_t v = t[std::size_t(k)];
                r[std::size_t(k)] = v == 0 ? 0 : v + 3;
            }
            std::swap(r[1], r[2]);
            m.triangles.push_back(r);
        }
        MeshTopology t = analyzeMesh(m);
        CHECK(t.nonManifoldVertices == 1);
        CHECK(t.nonManifoldEdges == 0);
        CHECK(t.boundaryEdges == 0);
        CHECK(t.misorientedEdges == 0);
        CHECK(t.components == 1);
        CHECK(!t.closedManifold());
        CHECK(t.volume == Approx(2.0 / 6).epsilon(1e-14));
    }
    SECTION("degenerate and invalid triangles") {
        IndexedMesh m = tetrahedron();
        m.triangles.push_back({0, 0, 1});
        m.triangles.push_back({0, 1, 9});
        MeshTopology t = analyzeMesh(m);
        CHECK(t.degenerateTriangles == 1);
        CHECK(t.invalidIndices == 1);
        CHECK(t.triangles == 4);
    }
}

TEST_CASE("welding identical points restores connectivity", "[mesh]") {
    IndexedMesh m = cube();
    // Triangle soup: every triangle with its own points (as STL stores them)
    IndexedMesh soup;
    for (const MeshTriangle& t : m.triangles) {
        std::uint32_t b = std::uint32_t(soup.points.size());
        for (std::uint32_t v : t) soup.points.push_back(m.points[v]);
        soup.triangles.push_back({b, b + 1, b + 2});
    }
    CHECK(analyzeMesh(soup).boundaryEdges == 36);
    std::size_t removed = weldIdenticalPoints(soup);
    CHECK(removed == 36 - 8);
    MeshTopology t = analyzeMesh(soup);
    CHECK(t.closedManifold());
    CHECK(t.vertices == 8);
    CHECK(t.volume == Approx(1.0).epsilon(1e-15));
}

TEST_CASE("triangle BVH agrees with brute force", "[mesh][bvh]") {
    // A random soup of triangles
    std::mt19937_64 rng(7);
    testing::Uniform u(-1, 1);
    IndexedMesh m;
    for (int i = 0; i < 300; ++i) {
        Vec3 c(u(rng), u(rng), u(rng));
        std::uint32_t b = std::uint32_t(m.points.size());
        for (int k = 0; k < 3; ++k) m.points.push_back(c + 0.2 * Vec3(u(rng), u(rng), u(rng)));
        m.triangles.push_back({b, b + 1, b + 2});
    }
    TriangleBvh bvh(m);
    CHECK(bvh.triangleCount() == 300);
    for (int r = 0; r < 500; ++r) {
        INFO("ray " << r);
        Ray ray(Vec3(u(rng), u(rng), u(rng)) * 3, Vec3(u(rng), u(rng), u(rng)));
        Real best = kInfinity;
        std::size_t count = 0;
        for (const MeshTriangle& t : m.triangles) {
            TriangleHit th;
            if (intersectTriangleWatertight(ray, m.points[t[0]], m.points[t[1]], m.points[t[2]], 0,
                                            kInfinity, th)) {
                best = std::min(best, th.t);
                ++count;
            }
        }
        MeshHit hit;
        bool found = bvh.closestHit(ray, 0, kInfinity, hit);
        CHECK(found == (best < kInfinity));
        if (found) CHECK(hit.t == best);
        CHECK(bvh.countHits(ray, 0, kInfinity) == count);

        Vec3 p = Vec3(u(rng), u(rng), u(rng)) * 1.5, q;
        Real d = bvh.closestPoint(p, q);
        Real brute = kInfinity;
        for (const MeshTriangle& t : m.triangles)
            brute = std::min(brute, (closestPointOnTriangle(p, m.points[t[0]], m.points[t[1]],
                                                            m.points[t[2]]) - p).norm());
        CHECK(d == brute);
    }
}

TEST_CASE("closest point on a triangle in each Voronoi region", "[mesh]") {
    Vec3 a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
    CHECK((closestPointOnTriangle(Vec3(-1, -1, 3), a, b, c) - a).norm() == 0);
    CHECK((closestPointOnTriangle(Vec3(3, -1, 1), a, b, c) - b).norm() == 0);
    CHECK((closestPointOnTriangle(Vec3(-1, 3, 1), a, b, c) - c).norm() == 0);
    CHECK((closestPointOnTriangle(Vec3(1, -1, 1), a, b, c) - Vec3(1, 0, 0)).norm() < 1e-15);
    CHECK((closestPointOnTriangle(Vec3(-1, 1, 1), a, b, c) - Vec3(0, 1, 0)).norm() < 1e-15);
    CHECK((closestPointOnTriangle(Vec3(2, 2, 1), a, b, c) - Vec3(1, 1, 0)).norm() < 1e-15);
    CHECK((closestPointOnTriangle(Vec3(0.5, 0.5, 1), a, b, c) - Vec3(0.5, 0.5, 0)).norm() < 1e-15);
}

#include <blobtree/polygonize/atomic_file.h>
#include <blobtree/polygonize/errors.h>

#include <filesystem>
#include <fstream>

TEST_CASE("atomic files: checked paths, nothing half-written", "[mesh][io]") {
    auto dir = std::filesystem::temp_directory_path() / "blobtree_test_atomic";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    std::string target = (dir / "out.obj").string();
    CHECK_NOTHROW(checkWritable(target));
    CHECK(std::filesystem::is_empty(dir));  // the probe is gone
    CHECK_THROWS_AS(checkWritable((dir / "missing" / "out.obj").string()), IoError);
    CHECK_THROWS_AS(checkWritable(dir.string()), IoError);
    {
        AtomicFile f(target);
        std::ofstream(f.temporaryPath()) << "data";
        CHECK(!std::filesystem::exists(target));
        f.commit();
    }
    CHECK(std::filesystem::exists(target));
    {
        AtomicFile f(target);  // never committed: the target keeps its content
        std::ofstream(f.temporaryPath()) << "partial";
    }
    std::ifstream in(target);
    std::string content;
    in >> content;
    CHECK(content == "data");
    std::size_t files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        (void)e;
        ++files;
    }
    CHECK(files == 1);
    {
        AtomicFile f(target);  // an empty result is refused
        CHECK_THROWS_AS(f.commit(), IoError);
    }
    std::filesystem::remove_all(dir);
}

#include <map>
#include <set>

TEST_CASE("mesh topology agrees with a brute-force count on random meshes", "[mesh]") {
    // Random triangles over few points: non-manifold edges and vertices, misoriented pairs,
    // repeated and out-of-range indices. The reference: a map from each undirected edge to
    // the directions of its half-edges, and each vertex's wedges grouped by a flood fill.
    std::mt19937_64 rng(11);
    for (int round = 0; round < 40; ++round) {
        INFO("round " << round);
        IndexedMesh m;
        std::uint32_t n = 4 + std::uint32_t(rng() % 30);
        testing::Uniform u(-1, 1);
        for (std::uint32_t i = 0; i < n; ++i) m.points.emplace_back(u(rng), u(rng), u(rng));
        std::size_t faces = 1 + rng() % 80;
        for (std::size_t f = 0; f < faces; ++f)
            m.triangles.push_back({std::uint32_t(rng() % (n + 1)), std::uint32_t(rng() % n),
                                   std::uint32_t(rng() % n)});
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<bool>> edges;
        std::map<std::uint32_t, std::vector<std::pair<std::uint32_t, std::uint32_t>>> wedges;
        std::size_t valid = 0;
        for (const MeshTriangle& t : m.triangles) {
            if (t[0] >= n || t[1] >= n || t[2] >= n) continue;
            if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
            ++valid;
            for (int i = 0; i < 3; ++i) {
                std::uint32_t a = t[std::size_t(i)], b = t[std::size_t((i + 1) % 3)];
                edges[{std::min(a, b), std::max(a, b)}].push_back(a < b);
                wedges[a].push_back({b, t[std::size_t((i + 2) % 3)]});
            }
        }
        std::size_t boundary = 0, nonManifold = 0, misoriented = 0, nonManifoldVertices = 0;
        for (const auto& [key, dirs] : edges) {
            boundary += dirs.size() == 1;
            nonManifold += dirs.size() >= 3;
            misoriented += dirs.size() == 2 && dirs[0] == dirs[1];
        }
        for (const auto& [v, w] : wedges) {
            // Flood fill over wedges sharing a neighbour
            std::vector<int> group(w.size(), -1);
            int groups = 0;
            for (std::size_t s = 0; s < w.size(); ++s) {
                if (group[s] >= 0) continue;
                std::vector<std::size_t> stack = {s};
                group[s] = groups;
                while (!stack.empty()) {
                    std::size_t k = stack.back();
                    stack.pop_back();
                    for (std::size_t j = 0; j < w.size(); ++j) {
                        bool linked = w[j].first == w[k].first || w[j].first == w[k].second ||
                                      w[j].second == w[k].first || w[j].second == w[k].second;
                        if (group[j] < 0 && linked) {
                            group[j] = groups;
                            stack.push_back(j);
                        }
                    }
                }
                ++groups;
            }
            nonManifoldVertices += groups > 1;
        }
        MeshTopology t = analyzeMesh(m);
        CHECK(t.triangles == valid);
        CHECK(t.vertices == wedges.size());
        CHECK(t.edges == edges.size());
        CHECK(t.boundaryEdges == boundary);
        CHECK(t.nonManifoldEdges == nonManifold);
        CHECK(t.misorientedEdges == misoriented);
        CHECK(t.nonManifoldVertices == nonManifoldVertices);
        CHECK(t.eulerCharacteristic ==
              (long long)wedges.size() - (long long)edges.size() + (long long)valid);
    }
}
