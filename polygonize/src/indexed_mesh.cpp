#include <blobtree/polygonize/indexed_mesh.h>

#include <algorithm>
#include <numeric>

namespace blobtree {

namespace {

/// Union-find with path halving.
struct DisjointSets {
    std::vector<std::uint32_t> parent;
    explicit DisjointSets(std::size_t n) { reset(n); }
    /// @p n singletons, reusing the storage.
    void reset(std::size_t n) {
        parent.resize(n);
        std::iota(parent.begin(), parent.end(), std::uint32_t(0));
    }
    std::uint32_t find(std::uint32_t x) {
        while (parent[x] != x) {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        return x;
    }
    void unite(std::uint32_t a, std::uint32_t b) {
        a = find(a);
        b = find(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
};

/// Sorts [first, last): insertion sort for the short runs of a mesh's vertex rows (a few
/// entries), std::sort beyond 16.
template <typename T, typename Less>
void sortSmall(T* first, T* last, Less less) {
    if (last - first > 16) {
        std::sort(first, last, less);
        return;
    }
    for (T* i = first + (first != last ? 1 : 0); i < last; ++i) {
        T x = *i;
        T* j = i;
        for (; j != first && less(x, *(j - 1)); --j) *j = *(j - 1);
        *j = x;
    }
}

bool validTriangle(const MeshTriangle& t, std::size_t n) {
    return t[0] < n && t[1] < n && t[2] < n;
}

bool repeatedIndex(const MeshTriangle& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

}  // namespace

long long MeshTopology::genus() const {
    if (!closedManifold() || eulerCharacteristic % 2 != 0) return -1;
    return static_cast<long long>(components) - eulerCharacteristic / 2;
}

MeshTopology analyzeMesh(const IndexedMesh& mesh) {
    MeshTopology topo;
    const std::size_t nPoints = mesh.points.size();

    // Collect the triangles that take part in the connectivity
    std::vector<std::uint32_t> faces;
    faces.reserve(mesh.triangles.size());
    std::vector<char> used(nPoints, 0);
    for (std::uint32_t f = 0; f < mesh.triangles.size(); ++f) {
        const MeshTriangle& t = mesh.triangles[f];
        if (!validTriangle(t, nPoints)) {
            ++topo.invalidIndices;
            continue;
        }
        const Vec3& a = mesh.points[t[0]];
        const Vec3& b = mesh.points[t[1]];
        const Vec3& c = mesh.points[t[2]];
        Vec3 n = (b - a).cross(c - a);
        if (repeatedIndex(t) || n.squaredNorm() == 0) ++topo.degenerateTriangles;
        if (repeatedIndex(t)) continue;
        faces.push_back(f);
        for (std::uint32_t v : t) used[v] = 1;
    }
    topo.triangles = faces.size();
    for (char u : used) topo.vertices += u ? 1 : 0;
    topo.unusedVertices = nPoints - topo.vertices;

    // The wedges (a, b) of each vertex v, one per triangle (v, a, b), in compressed rows by v
    // (counting sort). Every half-edge of an edge (v, u) is in a triangle at v, so v's row
    // holds all of them: u as the a of a wedge is the half-edge v -> u, as its b u -> v.
    // Edges are counted at their smaller vertex.
    struct Wedge {
        std::uint32_t a, b;
    };
    std::vector<std::size_t> rowStart(nPoints + 1, 0);
    for (std::uint32_t f : faces)
        for (std::uint32_t v : mesh.triangles[f]) ++rowStart[v + 1];
    for (std::size_t v = 0; v < nPoints; ++v) rowStart[v + 1] += rowStart[v];
    std::vector<Wedge> wedges(rowStart[nPoints]);
    {
        std::vector<std::size_t> fill(rowStart.begin(), rowStart.end() - 1);
        for (std::uint32_t f : faces) {
            const MeshTriangle& t = mesh.triangles[f];
            for (int i = 0; i < 3; ++i) wedges[fill[t[i]]++] = {t[(i + 1) % 3], t[(i + 2) % 3]};
        }
    }
    // (neighbour, 2 wedge + (0 for a, 1 for b)) pairs of one row
    struct Link {
        std::uint32_t neighbour, end;
    };
    std::vector<Link> links;
    auto byNeighbour = [](const Link& x, const Link& y) { return x.neighbour < y.neighbour; };
    DisjointSets sets(0);
    constexpr std::uint32_t kFanMax = 32;
    for (std::size_t v = 0; v < nPoints; ++v) {
        const auto n = static_cast<std::uint32_t>(rowStart[v + 1] - rowStart[v]);
        if (n == 0) continue;
        const Wedge* row = wedges.data() + rowStart[v];
        // A closed, consistently oriented fan: every b is the a of exactly one wedge, and
        // walking from a wedge to the one whose a is its b visits all n and comes back. Its
        // edges then have one half-edge each way, and the vertex is manifold.
        if (n <= kFanMax) {
            std::uint32_t next[kFanMax];
            bool fan = true;
            for (std::uint32_t k = 0; k < n && fan; ++k) {
                std::uint32_t matches = 0;
                for (std::uint32_t j = 0; j < n; ++j) {
                    if (row[j].a == row[k].b) {
                        next[k] = j;
                        ++matches;
                    }
                }
                fan = matches == 1;
            }
            if (fan) {
                std::uint32_t k = 0, steps = 0;
                do {
                    k = next[k];
                    ++steps;
                } while (k != 0 && steps <= n);
                fan = k == 0 && steps == n;
            }
            if (fan) {
                for (std::uint32_t k = 0; k < n; ++k) topo.edges += row[k].a > v ? 1 : 0;
                continue;
            }
        }
        // Any other row: the links ordered by neighbour give the edges at v (runs of one
        // neighbour) and, through a union-find over the wedges, the fans
        links.clear();
        for (std::uint32_t k = 0; k < n; ++k) {
            links.push_back({row[k].a, 2 * k});
            links.push_back({row[k].b, 2 * k + 1});
        }
        sortSmall(links.data(), links.data() + links.size(), byNeighbour);
        sets.reset(n);
        for (std::size_t i = 0; i < links.size();) {
            std::size_t j = i + 1;
            for (; j < links.size() && links[j].neighbour == links[i].neighbour; ++j)
                sets.unite(links[j].end / 2, links[i].end / 2);
            if (links[i].neighbour > v) {
                std::size_t count = j - i;
                ++topo.edges;
                if (count == 1) ++topo.boundaryEdges;
                if (count >= 3) ++topo.nonManifoldEdges;
                if (count == 2 && (links[i].end & 1) == (links[i + 1].end & 1))
                    ++topo.misorientedEdges;
            }
            i = j;
        }
        std::size_t groups = 0;
        for (std::uint32_t k = 0; k < n; ++k) groups += sets.find(k) == k ? 1 : 0;
        if (groups > 1) ++topo.nonManifoldVertices;
    }
    wedges = std::vector<Wedge>();

    // Connected components through shared vertices
    DisjointSets comps(nPoints);
    for (std::uint32_t f : faces) {
        const MeshTriangle& t = mesh.triangles[f];
        comps.unite(t[0], t[1]);
        comps.unite(t[1], t[2]);
    }
    for (std::uint32_t v = 0; v < nPoints; ++v)
        if (used[v] && comps.find(v) == v) ++topo.components;

    topo.eulerCharacteristic = static_cast<long long>(topo.vertices) -
                               static_cast<long long>(topo.edges) +
                               static_cast<long long>(topo.triangles);

    // Area and volume
    long double area = 0;
    for (std::uint32_t f : faces) {
        const MeshTriangle& t = mesh.triangles[f];
        area += 0.5L * static_cast<long double>(
                           (mesh.points[t[1]] - mesh.points[t[0]])
                               .cross(mesh.points[t[2]] - mesh.points[t[0]])
                               .norm());
    }
    topo.area = static_cast<Real>(area);
    topo.volume = meshVolume(mesh);
    return topo;
}

Real meshVolume(const IndexedMesh& mesh) {
    const std::size_t n = mesh.points.size();
    if (n == 0) return 0;
    // Sum around the centroid: the terms stay small for meshes far from the origin
    Vec3 c = Vec3::Zero();
    for (const Vec3& p : mesh.points) c += p;
    c /= Real(n);
    long double v = 0;
    for (const MeshTriangle& t : mesh.triangles) {
        if (!validTriangle(t, n)) continue;
        Vec3 a = mesh.points[t[0]] - c, b = mesh.points[t[1]] - c, d = mesh.points[t[2]] - c;
        v += static_cast<long double>(a.dot(b.cross(d)));
    }
    return static_cast<Real>(v / 6);
}

std::vector<Vec3> faceAreaNormals(const IndexedMesh& mesh) {
    std::vector<Vec3> normals(mesh.points.size(), Vec3::Zero());
    for (const MeshTriangle& t : mesh.triangles) {
        if (!validTriangle(t, mesh.points.size())) continue;
        Vec3 n = (mesh.points[t[1]] - mesh.points[t[0]]).cross(mesh.points[t[2]] - mesh.points[t[0]]);
        for (std::uint32_t v : t) normals[v] += n;
    }
    for (Vec3& n : normals) {
        Real len = n.norm();
        n = len > 0 ? Vec3(n / len) : Vec3::Zero();
    }
    return normals;
}

std::size_t weldIdenticalPoints(IndexedMesh& mesh) {
    const std::size_t n = mesh.points.size();
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), std::uint32_t(0));
    auto less = [&](std::uint32_t a, std::uint32_t b) {
        const Vec3& p = mesh.points[a];
        const Vec3& q = mesh.points[b];
        if (p.x() != q.x()) return p.x() < q.x();
        if (p.y() != q.y()) return p.y() < q.y();
        if (p.z() != q.z()) return p.z() < q.z();
        return a < b;
    };
    std::sort(order.begin(), order.end(), less);

    // Each run of equal points maps to the run's first member
    std::vector<std::uint32_t> rep(n);
    for (std::size_t i = 0; i < n;) {
        std::size_t j = i;
        while (j < n && mesh.points[order[j]] == mesh.points[order[i]]) ++j;
        std::uint32_t r = *std::min_element(order.begin() + std::ptrdiff_t(i),
                                            order.begin() + std::ptrdiff_t(j));
        for (std::size_t k = i; k < j; ++k) rep[order[k]] = r;
        i = j;
    }

    // Keep the used representatives, in their original order
    std::vector<char> keep(n, 0);
    for (MeshTriangle& t : mesh.triangles)
        for (std::uint32_t& v : t)
            if (v < n) {
                v = rep[v];
                keep[v] = 1;
            }
    std::vector<std::uint32_t> newIndex(n, 0);
    std::vector<Vec3> points, normals;
    const bool hasNormals = mesh.hasNormals();
    std::vector<Vec3> normalSum;
    if (hasNormals) {
        normalSum.assign(n, Vec3::Zero());
        for (std::size_t v = 0; v < n; ++v) normalSum[rep[v]] += mesh.normals[v];
    }
    for (std::uint32_t v = 0; v < n; ++v) {
        if (!keep[v]) continue;
        newIndex[v] = std::uint32_t(points.size());
        points.push_back(mesh.points[v]);
        if (hasNormals) {
            Real len = normalSum[v].norm();
            // isfinite first: a NaN never compares (readers may leave normals NaN)
            bool unit = std::isfinite(len) && len > 0;
            normals.push_back(unit ? Vec3(normalSum[v] / len) : mesh.normals[v]);
        }
    }
    for (MeshTriangle& t : mesh.triangles)
        for (std::uint32_t& v : t)
            if (v < n) v = newIndex[v];
    std::size_t removed = n - points.size();
    mesh.points = std::move(points);
    if (hasNormals) mesh.normals = std::move(normals);
    else mesh.normals.clear();
    return removed;
}

void flipOrientation(IndexedMesh& mesh) {
    for (MeshTriangle& t : mesh.triangles) std::swap(t[1], t[2]);
}

}  // namespace blobtree
