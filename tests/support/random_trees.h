#pragma once
// Seeded random BlobTrees with every node kind, for property tests.

#include <blobtree/tree/tree.h>

#include "random.h"

#include <vector>

namespace blobtree::testing {

class RandomTrees {
public:
    explicit RandomTrees(std::uint64_t seed) : m_rng(seed) {}

    /// Uniform in [a, b), the same numbers on every standard library (random.h).
    Real uniform(Real a, Real b) { return testing::uniform(m_rng, a, b); }
    /// Uniform in {a, ..., b}.
    int integer(int a, int b) { return uniformInt(m_rng, a, b); }
    Vec3 vec(Real r) { return Vec3(uniform(-r, r), uniform(-r, r), uniform(-r, r)); }

    KernelSpec kernel() {
        switch (integer(0, 5)) {
            case 0: return KernelSpec::wyvill();
            case 1: return KernelSpec::poly(integer(1, 5));
            case 2: return KernelSpec::metaball();
            case 3: return KernelSpec::blinn(uniform(1, 6));
            case 4: return KernelSpec::inverseSquare();
            // The last draw was a second poly(3); it is the cubic spline now, which keeps the
            // random numbers drawn for every seed as they were
            default: return KernelSpec::cubicSpline();
        }
    }

    Tree primitive() {
        Real R = uniform(0.4, 1.2);
        Real s = integer(0, 4) == 0 ? -uniform(0.2, 1.0) : uniform(0.5, 1.5);
        KernelSpec k = kernel();
        if (k.type == KernelType::InverseSquare) s *= 0.05;  // keep it from dominating
        Vec3 c = vec(1);
        switch (integer(0, 5)) {
            case 0: return point(c, R, s, k);
            case 1: return segment(c, c + vec(0.8) + Vec3(0.3, 0, 0), R, s, k);
            case 2: return triangle(c, c + Vec3(0.7, 0.1, 0), c + Vec3(0.2, 0.6, 0.3), R, s, k);
            case 3: {
                // An L-shaped (non-convex) polygon in a random plane.
                Vec3 u = vec(1).normalized(), v = u.unitOrthogonal();
                std::vector<Vec3> vs;
                Real a = uniform(0.3, 0.8);
                const Real pts[6][2] = {{0, 0}, {1, 0}, {1, 0.4}, {0.4, 0.4}, {0.4, 1}, {0, 1}};
                for (const auto& q : pts) vs.push_back(c + a * (q[0] * u + q[1] * v));
                return polygon(vs, R, s, k);
            }
            case 4: return circle(c, vec(1) + Vec3(0, 0, 0.1), uniform(0.3, 0.8), R * 0.6, s, k);
            default: return box(c, c + Vec3(uniform(0, 0.6), uniform(0, 0.6), uniform(0, 0.6)), R, s, k);
        }
    }

    Tree shape() {
        switch (integer(0, 5)) {
            case 0: return implicit(ImplicitShape::sphere(vec(1), uniform(0.3, 1)));
            case 1: {
                Vec3 lo = vec(1);
                return implicit(ImplicitShape::cube(lo, lo + Vec3(0.5, 0.7, 0.6)));
            }
            case 2: return implicit(ImplicitShape::torus(uniform(0.5, 1), uniform(0.1, 0.3)));
            case 3: return implicit(ImplicitShape::superellipsoid(uniform(0.3, 2), uniform(0.3, 2)));
            case 4: return implicit(ImplicitShape::ratioquadric(uniform(0.2, 1), uniform(0.2, 1), uniform(0.2, 1)));
            default: return implicit(ImplicitShape::cylinder(uniform(0.2, 0.6)));
        }
    }

    Affine affine() {
        Affine m = Affine::rotation(vec(1) + Vec3(0.01, 0, 0), uniform(-180, 180));
        Vec3 s(uniform(0.5, 2), uniform(0.5, 2), uniform(0.5, 2));
        if (integer(0, 1)) s = Vec3::Constant(s.x());
        m = Affine::translation(vec(1)) * m * Affine::scaling(s);
        return m;
    }

    /// A random tree of at most @p depth levels; subtrees are reused (instanced) from a pool.
    Tree tree(int depth, bool withImplicit = true, bool sumsOnly = false) {
        if (!m_pool.empty() && integer(0, 5) == 0 && !sumsOnly) {
            Tree t = m_pool[std::size_t(integer(0, int(m_pool.size()) - 1))];
            return integer(0, 1) ? t : t.transformed(affine());
        }
        if (depth <= 1) return (withImplicit && integer(0, 6) == 0) ? shape() : primitive();
        Tree t;
        int kind = integer(0, 9);
        if (sumsOnly && kind >= 3 && kind <= 6) kind = 0;
        switch (kind) {
            case 0:
            case 1:
            case 2: {
                std::vector<Tree> c;
                int n = integer(1, 6);
                for (int i = 0; i < n; ++i) c.push_back(tree(depth - 1, withImplicit, sumsOnly));
                t = sum(c);
                break;
            }
            case 3:
            case 4: {
                std::vector<Tree> c;
                int n = integer(1, 4);
                for (int i = 0; i < n; ++i) c.push_back(tree(depth - 1, withImplicit, sumsOnly));
                t = max(c);
                break;
            }
            case 5: {
                std::vector<Tree> c;
                int n = integer(1, 3);
                for (int i = 0; i < n; ++i) c.push_back(tree(depth - 1, withImplicit, sumsOnly));
                t = min(c);
                break;
            }
            case 6: t = difference(tree(depth - 1, withImplicit, sumsOnly), tree(depth - 1, withImplicit, sumsOnly)); break;
            case 7:
            case 8: t = tree(depth - 1, withImplicit, sumsOnly).transformed(affine()); break;
            default: t = primitive(); break;
        }
        if (integer(0, 3) == 0) m_pool.push_back(t);
        return t;
    }

    void clearPool() { m_pool.clear(); }

private:
    Rng m_rng;
    std::vector<Tree> m_pool;
};

}  // namespace blobtree::testing
