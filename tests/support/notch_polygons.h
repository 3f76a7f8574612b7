#pragma once
// Non-convex polygons whose nearest edge changes along a ray between edges that share no cut:
// an L (across its notch, the two sides of the reflex corner) and a U (across its gap, the
// inner sides of its two teeth), placed rigidly at random, with ray endpoints on both sides.

#include "random_trees.h"

#include <algorithm>
#include <utility>
#include <vector>

namespace blobtree::testing {

struct NotchPolygon {
    bool gap = false;  ///< the U (true) or the L
    Mat3 rot = Mat3::Identity();
    Vec3 shift = Vec3::Zero();
    std::vector<Vec3> vertices;

    /// A point given in the shape's own frame (the polygon lies in z = 0).
    Vec3 place(Real x, Real y, Real z) const { return rot * Vec3(x, y, z) + shift; }

    /// Two points about @p z over the plane on the two sides of the notch or the gap, in random
    /// order.
    std::pair<Vec3, Vec3> sides(RandomTrees& r, Real z) const {
        Vec3 a, b;
        if (gap) {
            a = place(r.uniform(0.3, 0.7), r.uniform(0.9, 1.8), z);
            b = place(r.uniform(1.3, 1.7), r.uniform(0.9, 1.8), z + r.uniform(-0.05, 0.05));
        } else {
            a = place(r.uniform(0.8, 1.8), r.uniform(0.65, 0.9), z);
            b = place(r.uniform(0.65, 0.9), r.uniform(0.8, 1.8), z + r.uniform(-0.05, 0.05));
        }
        if (r.integer(0, 1)) std::swap(a, b);
        return {a, b};
    }
};

/// The polygon's edge nearest to x by brute force (the first of near-ties: a shared vertex is
/// not a change), the tests' own geometry, independent of the library's.
inline int nearestEdge(const std::vector<Vec3>& vs, const Vec3& x) {
    int best = 0;
    Real bd = kInfinity;
    for (std::size_t i = 0; i < vs.size(); ++i) {
        Vec3 e = vs[(i + 1) % vs.size()] - vs[i];
        Real l = std::clamp((x - vs[i]).dot(e) / e.squaredNorm(), Real(0), Real(1));
        Real dd = (x - vs[i] - l * e).squaredNorm();
        if (dd < bd - 1e-12) {
            bd = dd;
            best = int(i);
        }
    }
    return best;
}

/// The L (gap false) or the U (gap true), 2 x 2 with arms 0.6 wide, at a random rigid placement.
inline NotchPolygon notchPolygon(RandomTrees& r, bool gap) {
    static const std::vector<Vec2> L = {{0, 0}, {2, 0}, {2, 0.6}, {0.6, 0.6}, {0.6, 2}, {0, 2}};
    static const std::vector<Vec2> U = {{0, 0}, {2, 0}, {2, 2}, {1.4, 2}, {1.4, 0.6}, {0.6, 0.6}, {0.6, 2}, {0, 2}};
    NotchPolygon np;
    np.gap = gap;
    np.rot = Affine::rotation(r.vec(1) + Vec3(0, 0, 0.01), r.uniform(-180, 180)).A;
    np.shift = r.vec(1);
    for (const Vec2& q : gap ? U : L) np.vertices.push_back(np.place(q.x(), q.y(), 0));
    return np;
}

}  // namespace blobtree::testing
