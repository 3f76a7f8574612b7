#pragma once
/// @file csg_reference.h
/// A long double reference for trees of implicit shapes under max / min / difference /
/// transform (and, for mixed trees, sums of skeletal primitives): the field g = f - iso with
/// its gradient by forward-mode differentiation, evaluated from the formulas of implicit.h
/// written out here (ImplicitShape::value is not called), transforms inverted in long double
/// from worldFromChild, CSG by max / min / min(g_a, -g_b). Skeletal primitives are evaluated
/// by the double primitiveField of tree.h (the blob side of mixed trees only).
///
/// The ray tools sample g along a ray densely and bisect each sign change in long double,
/// giving the reference crossings; crossings closer than a margin to a neighbour are grazes
/// (a thin chord of the solid or a thin gap), which an intersector may report or not.

#include <blobtree/raymarch/ray.h>
#include <blobtree/tree/tree.h>

#include <cmath>
#include <unordered_map>
#include <vector>

namespace blobtree::testing {

using LD = long double;

/// A long double with its gradient with respect to the world point.
struct Dual {
    LD v = 0;
    LD g[3] = {0, 0, 0};
    Dual() = default;
    Dual(LD value) : v(value) {}  // NOLINT: constants convert implicitly
};

inline Dual operator+(const Dual& a, const Dual& b) {
    Dual r(a.v + b.v);
    for (int k = 0; k < 3; ++k) r.g[k] = a.g[k] + b.g[k];
    return r;
}
inline Dual operator-(const Dual& a, const Dual& b) {
    Dual r(a.v - b.v);
    for (int k = 0; k < 3; ++k) r.g[k] = a.g[k] - b.g[k];
    return r;
}
inline Dual operator-(const Dual& a) { return Dual(0) - a; }
inline Dual operator*(const Dual& a, const Dual& b) {
    Dual r(a.v * b.v);
    for (int k = 0; k < 3; ++k) r.g[k] = a.g[k] * b.v + a.v * b.g[k];
    return r;
}
inline Dual operator/(const Dual& a, const Dual& b) {
    Dual r(a.v / b.v);
    for (int k = 0; k < 3; ++k) r.g[k] = (a.g[k] * b.v - a.v * b.g[k]) / (b.v * b.v);
    return r;
}
/// The derivative chain through a scalar function with value fv and derivative dv at a.
inline Dual chain(const Dual& a, LD fv, LD dv) {
    Dual r(fv);
    for (int k = 0; k < 3; ++k) r.g[k] = dv * a.g[k];
    return r;
}

inline LD valueOf(LD x) { return x; }
inline LD valueOf(const Dual& x) { return x.v; }
inline LD absT(LD x) { return fabsl(x); }
inline Dual absT(const Dual& x) { return x.v < 0 ? -x : x; }
inline LD sqrtT(LD x) { return sqrtl(x); }
inline Dual sqrtT(const Dual& x) {
    LD s = sqrtl(x.v);
    return chain(x, s, s > 0 ? 0.5L / s : 0);
}
/// |x|^e (e > 0); the derivative is taken as 0 at x = 0 (implicit.h's symmetric choice).
inline LD powAbs(LD x, LD e) { return powl(fabsl(x), e); }
inline Dual powAbs(const Dual& x, LD e) {
    LD a = fabsl(x.v);
    if (a == 0) return chain(x, 0, 0);
    LD p = powl(a, e);
    return chain(x, p, e * p / a * (x.v < 0 ? -1 : 1));
}
template <typename T>
T maxT(const T& a, const T& b) {
    return valueOf(a) >= valueOf(b) ? a : b;
}
template <typename T>
T minT(const T& a, const T& b) {
    return valueOf(a) <= valueOf(b) ? a : b;
}
template <typename T>
T intPow(const T& x, int n) {
    T r(1);
    for (int i = 0; i < n; ++i) r = r * x;
    return r;
}

/// F of implicit.h (F < 0 inside) at p = (x, y, z) in the shape's space.
template <typename T>
T shapeFunction(const ImplicitShape& s, const T p[3]) {
    const T &x = p[0], &y = p[1], &z = p[2];
    switch (s.type) {
        case ShapeType::Sphere: {
            T r2(0);
            for (int i = 0; i < 3; ++i)
                r2 = r2 + (p[i] - LD(s.center[i])) * (p[i] - LD(s.center[i]));
            return r2 - LD(s.radius) * LD(s.radius);
        }
        case ShapeType::Cube: {
            T m = absT(p[0] - 0.5L * (LD(s.lo[0]) + s.hi[0])) - 0.5L * (LD(s.hi[0]) - s.lo[0]);
            for (int i = 1; i < 3; ++i)
                m = maxT(m, absT(p[i] - 0.5L * (LD(s.lo[i]) + s.hi[i])) -
                                0.5L * (LD(s.hi[i]) - s.lo[i]));
            return m;
        }
        case ShapeType::Torus: {
            T ring = LD(s.major) - sqrtT(x * x + y * y);
            return ring * ring + z * z - LD(s.minor) * LD(s.minor);
        }
        case ShapeType::Cylinder:
            return x * x + y * y - LD(s.radius) * LD(s.radius);
        case ShapeType::Paraboloid:
            return x * x + y * y - z;
        case ShapeType::Hyperboloid:
            return x * x + y * y - z * z - T(1);
        case ShapeType::Quadric: {
            const std::array<Real, 10>& c = s.coefficients;
            return LD(c[0]) * x * x + LD(c[1]) * y * y + LD(c[2]) * z * z + LD(c[3]) * x * y +
                   LD(c[4]) * x * z + LD(c[5]) * y * z + LD(c[6]) * x + LD(c[7]) * y +
                   LD(c[8]) * z + T(LD(c[9]));
        }
        case ShapeType::Superellipsoid: {
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            T xy = powAbs(x, 2 / e2) + powAbs(y, 2 / e2);
            return powAbs(xy, e2 / e1) + powAbs(z, 2 / e1) - T(1);
        }
        case ShapeType::Supertoroid: {
            LD e1 = s.exponents[0], e2 = s.exponents[1], minor = fabsl(LD(s.minor));
            T radial = powAbs(powAbs(x, 2 / e2) + powAbs(y, 2 / e2), e2 / 2);
            return powAbs((radial - LD(s.major)) / minor, 2 / e1) + powAbs(z / minor, 2 / e1) -
                   T(1);
        }
        case ShapeType::Ratioquadric: {
            T sum(-1);
            for (int i = 0; i < 3; ++i) {
                LD q = s.exponents[i];
                T u = p[i] * p[i];
                sum = sum + u / (T(q) + (1 - q) * u);
            }
            return sum;
        }
        case ShapeType::Polynomial: {
            T f(0);
            for (const PolynomialTerm& t : s.terms)
                f = f + LD(t.c) * intPow(x, std::max(t.i, 0)) * intPow(y, std::max(t.j, 0)) *
                            intPow(z, std::max(t.k, 0));
            return f;
        }
    }
    return T(0);
}

/// The inverse of @p a in long double: the double inverse refined by one Newton-Schulz step
/// X <- X + X (I - A X), which squares its relative error (about 1e-16 times the condition
/// number) to below the long double rounding.
inline void inverseLD(const Mat3& a, LD out[3][3]) {
    Mat3 x0 = a.inverse();
    LD r[3][3];  // I - A X
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            LD s = i == j ? 1 : 0;
            for (int k = 0; k < 3; ++k) s -= LD(a(i, k)) * x0(k, j);
            r[i][j] = s;
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            LD s = x0(i, j);
            for (int k = 0; k < 3; ++k) s += LD(x0(i, k)) * r[k][j];
            out[i][j] = s;
        }
}

/// The tree flattened (shared subtrees once), with long double inverse transforms.
class CsgReference {
  public:
    CsgReference(const Tree& tree, const FieldParams& params = {}) : m_params(params) {
        std::unordered_map<const Node*, int> seen;
        m_root = add(tree, seen);
    }

    /// g = f - iso at p (> 0 inside the solid).
    LD g(const Vec3& p) const {
        LD q[3] = {p.x(), p.y(), p.z()};
        return eval<LD>(m_root, q);
    }
    /// g with its world gradient at p.
    Dual gradient(const Vec3& p) const {
        Dual q[3];
        seed(p, q);
        return eval<Dual>(m_root, q);
    }
    /// g on the ray o + t d, evaluated in long double.
    LD onRay(const Ray& r, LD t) const {
        LD q[3];
        for (int i = 0; i < 3; ++i) q[i] = LD(r.o[i]) + t * LD(r.d[i]);
        return eval<LD>(m_root, q);
    }
    /// Distance estimate |g| / |grad g| of the CSG field at p (the active leaf's).
    LD distance(const Vec3& p) const { return distanceOf(gradient(p)); }
    static LD distanceOf(const Dual& d) {
        LD n = sqrtl(d.g[0] * d.g[0] + d.g[1] * d.g[1] + d.g[2] * d.g[2]);
        return n > 0 ? fabsl(d.v) / n : LD(INFINITY);
    }
    /// Outward unit normal -grad g / |grad g| (double).
    static Vec3 normalOf(const Dual& d) {
        LD n = sqrtl(d.g[0] * d.g[0] + d.g[1] * d.g[1] + d.g[2] * d.g[2]);
        return n > 0 ? Vec3(double(-d.g[0] / n), double(-d.g[1] / n), double(-d.g[2] / n))
                     : Vec3::Zero();
    }
    /// The leaves' contributions at p as the CSG sees them: each implicit leaf's g (and each
    /// blob, a sum or a primitive outside a sum), negated once per difference it is the
    /// subtrahend of, with gradients. The CSG value is a max / min over these.
    std::vector<Dual> leaves(const Vec3& p) const {
        Dual q[3];
        seed(p, q);
        std::vector<Dual> out;
        collect(m_root, q, 1, out);
        return out;
    }

  private:
    struct RefNode {
        NodeType type = NodeType::Sum;
        const Node* node = nullptr;
        std::vector<int> kids;
        LD inv[3][3] = {};  ///< childFromWorld linear part, inverted in long double
        LD b[3] = {};       ///< worldFromChild translation
    };

    static void seed(const Vec3& p, Dual q[3]) {
        for (int i = 0; i < 3; ++i) {
            q[i] = Dual(p[i]);
            q[i].g[i] = 1;
        }
    }

    int add(const Tree& t, std::unordered_map<const Node*, int>& seen) {
        auto it = seen.find(t.id());
        if (it != seen.end()) return it->second;
        RefNode r;
        r.type = t.type();
        r.node = t.id();
        for (const Tree& c : t.children()) r.kids.push_back(add(c, seen));
        if (r.type == NodeType::Transform) {
            const Affine& m = t.node().transform().worldFromChild;
            inverseLD(m.A, r.inv);
            for (int i = 0; i < 3; ++i) r.b[i] = m.b[i];
        }
        m_nodes.push_back(std::move(r));
        int index = int(m_nodes.size()) - 1;
        seen.emplace(t.id(), index);
        return index;
    }

    template <typename T>
    void toChild(const RefNode& r, const T p[3], T q[3]) const {
        T d[3] = {p[0] - r.b[0], p[1] - r.b[1], p[2] - r.b[2]};
        for (int i = 0; i < 3; ++i)
            q[i] = r.inv[i][0] * d[0] + r.inv[i][1] * d[1] + r.inv[i][2] * d[2];
    }

    /// A primitive's field (double) minus iso, with its gradient carried to T.
    static LD lift(const LD[3], Real f, const Vec3&) { return f; }
    static Dual lift(const Dual p[3], Real f, const Vec3& grad) {
        Dual r(f);
        for (int k = 0; k < 3; ++k)
            for (int i = 0; i < 3; ++i) r.g[k] += grad[i] * p[i].g[k];
        return r;
    }

    template <typename T>
    T eval(int index, const T p[3]) const {
        const RefNode& r = m_nodes[index];
        const Real iso = m_params.iso;
        switch (r.type) {
            case NodeType::Implicit:
                return -shapeFunction(r.node->shape(), p);
            case NodeType::Primitive: {
                Vec3 grad;
                Vec3 pd(double(valueOf(p[0])), double(valueOf(p[1])), double(valueOf(p[2])));
                Real f = primitiveField(r.node->primitive(), pd, m_params.threshold(), &grad);
                return lift(p, f, grad) - T(iso);
            }
            case NodeType::Particles: {
                // The particles as point primitives, summed in index order
                const ParticleSet& ps = r.node->particles();
                Vec3 pd(double(valueOf(p[0])), double(valueOf(p[1])), double(valueOf(p[2])));
                Real f = 0;
                Vec3 grad = Vec3::Zero();
                for (std::size_t j = 0; j < ps.size(); ++j) {
                    Primitive prim{PointSkeleton{ps.position(j)}, ps.radiusOf(j),
                                   ps.strengthOf(j), ps.input.kernel};
                    Vec3 gj;
                    f += primitiveField(prim, pd, m_params.threshold(), &gj);
                    grad += gj;
                }
                return lift(p, f, grad) - T(iso);
            }
            case NodeType::Sum: {
                T s = eval(r.kids[0], p);
                for (std::size_t i = 1; i < r.kids.size(); ++i) s = s + eval(r.kids[i], p) + T(iso);
                return s;
            }
            case NodeType::Max:
            case NodeType::Min: {
                T m = eval(r.kids[0], p);
                for (std::size_t i = 1; i < r.kids.size(); ++i)
                    m = r.type == NodeType::Max ? maxT(m, eval(r.kids[i], p))
                                                : minT(m, eval(r.kids[i], p));
                return m;
            }
            case NodeType::Difference:
                return minT(eval(r.kids[0], p), -eval(r.kids[1], p));
            case NodeType::Transform: {
                T q[3];
                toChild(r, p, q);
                return eval(r.kids[0], q);
            }
        }
        return T(0);
    }

    void collect(int index, const Dual p[3], int sign, std::vector<Dual>& out) const {
        const RefNode& r = m_nodes[index];
        switch (r.type) {
            case NodeType::Implicit:
            case NodeType::Primitive:
            case NodeType::Particles:
            case NodeType::Sum: {
                Dual v = eval(index, p);
                out.push_back(sign > 0 ? v : -v);
                return;
            }
            case NodeType::Max:
            case NodeType::Min:
                for (int k : r.kids) collect(k, p, sign, out);
                return;
            case NodeType::Difference:
                collect(r.kids[0], p, sign, out);
                collect(r.kids[1], p, -sign, out);
                return;
            case NodeType::Transform: {
                Dual q[3];
                toChild(r, p, q);
                collect(r.kids[0], q, sign, out);
                return;
            }
        }
    }

    FieldParams m_params;
    std::vector<RefNode> m_nodes;
    int m_root = 0;
};

/// A reference crossing of the ray: t and whether the ray enters the solid there.
struct RefCrossing {
    LD t = 0;
    bool entering = true;
};

/// The sign changes of g over @p samples equal steps of [t0, t1], each bisected in long
/// double to the resolution of the step times 2^-60.
inline std::vector<RefCrossing> denseCrossings(const CsgReference& ref, const Ray& ray, LD t0,
                                               LD t1, int samples) {
    std::vector<RefCrossing> out;
    LD a = t0;
    bool inA = ref.onRay(ray, a) > 0;
    for (int i = 1; i <= samples; ++i) {
        LD b = t0 + (t1 - t0) * i / samples;
        bool inB = ref.onRay(ray, b) > 0;
        if (inA != inB) {
            LD lo = a, hi = b;
            for (int it = 0; it < 60; ++it) {
                LD m = 0.5L * (lo + hi);
                if ((ref.onRay(ray, m) > 0) == inA)
                    lo = m;
                else
                    hi = m;
            }
            out.push_back({0.5L * (lo + hi), inB});
        }
        a = b;
        inA = inB;
    }
    return out;
}

/// True if crossing i has a neighbour closer than @p margin (in distance along the ray):
/// with it, it bounds a chord of the solid or a gap thinner than the margin.
inline bool isGraze(const std::vector<RefCrossing>& c, std::size_t i, LD margin, LD dNorm) {
    if (i > 0 && (c[i].t - c[i - 1].t) * dNorm <= margin) return true;
    if (i + 1 < c.size() && (c[i + 1].t - c[i].t) * dNorm <= margin) return true;
    return false;
}

/// The parameter range of @p ray inside @p box (empty: lo > hi), in long double.
inline void clipToBox(const Ray& ray, const AABB& box, LD& lo, LD& hi) {
    lo = -LD(INFINITY);
    hi = LD(INFINITY);
    for (int i = 0; i < 3; ++i) {
        if (ray.d[i] == 0) {
            if (ray.o[i] < box.lo[i] || ray.o[i] > box.hi[i]) {
                lo = 1;
                hi = 0;
                return;
            }
            continue;
        }
        LD a = (LD(box.lo[i]) - ray.o[i]) / ray.d[i], b = (LD(box.hi[i]) - ray.o[i]) / ray.d[i];
        if (a > b) std::swap(a, b);
        lo = std::max(lo, a);
        hi = std::min(hi, b);
    }
}

}  // namespace blobtree::testing
