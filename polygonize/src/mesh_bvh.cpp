#include <blobtree/polygonize/mesh_bvh.h>
#include <blobtree/raymarch/slab.h>
#include <blobtree/raymarch/triangle.h>

#include <algorithm>
#include <numeric>

namespace blobtree {

Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    // Ericson 2005, 5.1.5: Voronoi regions of the vertices, edges and face
    Vec3 ab = b - a, ac = c - a, ap = p - a;
    Real d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return a;
    Vec3 bp = p - b;
    Real d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return b;
    Real vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
    Vec3 cp = p - c;
    Real d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return c;
    Real vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
    Real va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
    Real denom = 1 / (va + vb + vc);
    Real v = vb * denom, w = vc * denom;
    return a + v * ab + w * ac;
}

TriangleBvh::TriangleBvh(const IndexedMesh& mesh, int leafSize) {
    const std::size_t n = mesh.points.size();
    for (std::uint32_t f = 0; f < mesh.triangles.size(); ++f) {
        const MeshTriangle& t = mesh.triangles[f];
        if (t[0] >= n || t[1] >= n || t[2] >= n) continue;
        const Vec3 &a = mesh.points[t[0]], &b = mesh.points[t[1]], &c = mesh.points[t[2]];
        if ((b - a).cross(c - a).squaredNorm() == 0) continue;
        m_tris.push_back({a, b, c, f});
    }
    if (m_tris.empty()) return;
    leafSize = std::max(1, leafSize);

    std::vector<Vec3> centroid(m_tris.size());
    std::vector<AABB> box(m_tris.size());
    for (std::size_t i = 0; i < m_tris.size(); ++i) {
        box[i].extend(m_tris[i].p0);
        box[i].extend(m_tris[i].p1);
        box[i].extend(m_tris[i].p2);
        centroid[i] = box[i].center();
        m_bounds.extend(box[i]);
    }
    std::vector<std::uint32_t> order(m_tris.size());
    std::iota(order.begin(), order.end(), std::uint32_t(0));

    // Median split on the longest axis of the centroids' box, depth first
    struct Task {
        std::uint32_t node, begin, end;
    };
    m_nodes.reserve(2 * m_tris.size() / std::size_t(leafSize) + 1);
    m_nodes.emplace_back();
    std::vector<Task> stack{{0, 0, std::uint32_t(order.size())}};
    while (!stack.empty()) {
        Task task = stack.back();
        stack.pop_back();
        AABB nb, cb;
        for (std::uint32_t i = task.begin; i < task.end; ++i) {
            nb.extend(box[order[i]]);
            cb.extend(centroid[order[i]]);
        }
        m_nodes[task.node].box = nb;
        std::uint32_t count = task.end - task.begin;
        Vec3 ext = cb.extent();
        int axis = 0;
        if (ext.y() > ext[axis]) axis = 1;
        if (ext.z() > ext[axis]) axis = 2;
        if (count <= std::uint32_t(leafSize) || !(ext[axis] > 0)) {
            m_nodes[task.node].first = task.begin;
            m_nodes[task.node].count = count;
            continue;
        }
        std::uint32_t mid = task.begin + count / 2;
        std::nth_element(order.begin() + task.begin, order.begin() + mid, order.begin() + task.end,
                         [&](std::uint32_t a, std::uint32_t b) {
                             return centroid[a][axis] < centroid[b][axis];
                         });
        // The two children are consecutive; first holds the left one
        std::uint32_t left = std::uint32_t(m_nodes.size());
        m_nodes.emplace_back();
        std::uint32_t right = std::uint32_t(m_nodes.size());
        m_nodes.emplace_back();
        m_nodes[task.node].first = left;
        m_nodes[task.node].count = 0;
        stack.push_back({right, mid, task.end});
        stack.push_back({left, task.begin, mid});
    }
    // Permute the triangles into leaf order
    std::vector<Tri> sorted(m_tris.size());
    for (std::size_t i = 0; i < order.size(); ++i) sorted[i] = m_tris[order[i]];
    m_tris = std::move(sorted);
}

bool TriangleBvh::closestHit(const Ray& ray, Real tMin, Real tMax, MeshHit& hit) const {
    if (m_nodes.empty()) return false;
    RaySlabData slab(ray);
    WatertightRay wr(ray);
    if (!slab.valid || !wr.valid) return false;
    bool found = false;
    Real tBest = tMax;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = m_nodes[stack[--top]];
        Real t0, t1;
        if (!intersectAABB(ray, slab, node.box, tMin, tBest, t0, t1)) continue;
        if (node.count > 0) {
            for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
                TriangleHit th;
                const Tri& tri = m_tris[i];
                if (intersectTriangleWatertight(wr, tri.p0, tri.p1, tri.p2, tMin, tBest, th)) {
                    tBest = th.t;
                    hit.t = th.t;
                    hit.triangle = tri.id;
                    hit.b0 = th.b0;
                    hit.b1 = th.b1;
                    hit.b2 = th.b2;
                    found = true;
                }
            }
            continue;
        }
        // Children hit by the ray, the nearer one popped first
        std::uint32_t left = node.first, right = node.first + 1;
        Real tl0, tl1, tr0, tr1;
        bool hl = intersectAABB(ray, slab, m_nodes[left].box, tMin, tBest, tl0, tl1);
        bool hr = intersectAABB(ray, slab, m_nodes[right].box, tMin, tBest, tr0, tr1);
        if (top + 2 > 128) continue;  // the median split keeps the depth near log2(n)
        if (hl && hr) {
            if (tl0 <= tr0) {
                stack[top++] = right;
                stack[top++] = left;
            } else {
                stack[top++] = left;
                stack[top++] = right;
            }
        } else if (hl) {
            stack[top++] = left;
        } else if (hr) {
            stack[top++] = right;
        }
    }
    return found;
}

std::size_t TriangleBvh::countHits(const Ray& ray, Real tMin, Real tMax) const {
    if (m_nodes.empty()) return 0;
    RaySlabData slab(ray);
    WatertightRay wr(ray);
    if (!slab.valid || !wr.valid) return 0;
    std::size_t hits = 0;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = m_nodes[stack[--top]];
        Real t0, t1;
        if (!intersectAABB(ray, slab, node.box, tMin, tMax, t0, t1)) continue;
        if (node.count > 0) {
            for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
                TriangleHit th;
                const Tri& tri = m_tris[i];
                if (intersectTriangleWatertight(wr, tri.p0, tri.p1, tri.p2, tMin, tMax, th)) ++hits;
            }
            continue;
        }
        if (top + 2 > 128) continue;
        stack[top++] = node.first;
        stack[top++] = node.first + 1;
    }
    return hits;
}

Real TriangleBvh::closestPoint(const Vec3& p, Vec3& closest, std::uint32_t* triangle) const {
    if (m_nodes.empty()) return kInfinity;
    Real best2 = kInfinity;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = m_nodes[stack[--top]];
        Real d = node.box.distanceTo(p);
        if (d * d > best2) continue;
        if (node.count > 0) {
            for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
                const Tri& tri = m_tris[i];
                Vec3 q = closestPointOnTriangle(p, tri.p0, tri.p1, tri.p2);
                Real d2 = (q - p).squaredNorm();
                if (d2 < best2) {
                    best2 = d2;
                    closest = q;
                    if (triangle) *triangle = tri.id;
                }
            }
            continue;
        }
        if (top + 2 > 128) continue;
        std::uint32_t left = node.first, right = node.first + 1;
        // Nearer child last, so it is popped first
        Real dl = m_nodes[left].box.distanceTo(p), dr = m_nodes[right].box.distanceTo(p);
        if (dl < dr) {
            stack[top++] = right;
            stack[top++] = left;
        } else {
            stack[top++] = left;
            stack[top++] = right;
        }
    }
    return std::sqrt(best2);
}

}  // namespace blobtree
