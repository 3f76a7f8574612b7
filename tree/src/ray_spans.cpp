#include <blobtree/tree/ray_spans.h>

#include "program_data.h"

#include <algorithm>

namespace blobtree {

bool isPiecewisePolynomial(const Program& program, SkeletonSet exact) {
    exact = exact.intersection(kExactRaySkeletons);
    const detail::ProgramData& d = program.data();
    if (d.tapes.size() != 1) return false;
    const detail::Tape& t = *d.tapes[0];
    for (const detail::Clause& c : t.clauses)
        if (!detail::opInfo(c.op).raySum) return false;
    int degree = 0;
    for (const detail::PrimGroup& g : t.prims) {
        if (g.op != detail::GroupOp::Sum) return false;
        for (std::size_t m = 0; m < g.size(); ++m) {
            if (!exact.contains(g.skel[m])) return false;
        }
        for (const Kernel& k : g.kernels) {
            if (!k.isPolynomial()) return false;
            Real c[17];
            degree = std::max(degree, 2 * (k.polynomialCoefficients(c) - 1));
        }
    }
    return degree <= PolynomialSpan::kMaxDegree;
}

RaySpans::RaySpans(const Program& program) : m_program(program) {
    // Each group's kernels as polynomials in u, looked up per span member in next()
    const detail::ProgramData& d = program.data();
    if (d.tapes.empty()) return;
    for (const detail::PrimGroup& g : d.tapes[0]->prims) {
        m_kernelBase.push_back(std::uint32_t(m_kernelPolys.size()));
        for (const Kernel& k : g.kernels) {
            KernelPolynomial kp;
            kp.n = k.polynomialCoefficients(kp.c);
            m_kernelPolys.push_back(kp);
        }
    }
}

namespace {

/// Slab test of the ray against a box.
bool slab(const AABB& b, const Vec3& o, const Vec3& invD, Real& t0, Real& t1) {
    for (int i = 0; i < 3; ++i) {
        Real tNear = (b.lo[i] - o[i]) * invD[i];
        Real tFar = (b.hi[i] - o[i]) * invD[i];
        if (tNear > tFar) std::swap(tNear, tFar);
        tFar *= tFar > 0 ? 1 + 2 * gamma(3) : 1 - 2 * gamma(3);  // conservative (Ize 2013)
        t0 = tNear > t0 ? tNear : t0;
        t1 = tFar < t1 ? tFar : t1;
        if (t0 > t1) return false;
    }
    return true;
}

/// slab() for a ray that runs inside the planes of the slabs in @p parallel (a bit per axis):
/// on those axes it is inside the closed slab for every t or for none, decided by comparing the
/// origin with the planes, without the 0 * inf = NaN that the inverse direction would give on
/// a plane. The other axes as in slab().
bool slabParallel(const AABB& b, const Vec3& o, const Vec3& invD, unsigned parallel, Real& t0,
                  Real& t1) {
    AABB rest = b;
    for (int i = 0; i < 3; ++i) {
        if ((parallel >> i & 1u) == 0) continue;
        if (!(o[i] >= b.lo[i] && o[i] <= b.hi[i])) return false;
        rest.lo[i] = -kInfinity;  // (-inf - o) * +-inf: an infinite end, never NaN
        rest.hi[i] = kInfinity;
    }
    return slab(rest, o, invD, t0, t1);
}

/// A parameter strictly inside the piece [lo, hi] of a ray (either end may be infinite), where
/// the closest feature is the piece's.
Real insidePiece(Real lo, Real hi) {
    if (std::isfinite(lo) && std::isfinite(hi)) return 0.5 * (lo + hi);
    if (std::isfinite(hi)) return hi - std::max(Real(1), std::fabs(hi));
    if (std::isfinite(lo)) return lo + std::max(Real(1), std::fabs(lo));
    return 0;
}

/// The parameters where |w + t dp|^2 < r2, with a = |dp|^2 > 0: false if none. The quarter
/// discriminant (w.dp)^2 - a (|w|^2 - r2) is computed as a r2 - |w x dp|^2 (Lagrange's
/// identity), which does not cancel when the ball is small against its distance |w|.
inline bool ballInterval(const Vec3& w, const Vec3& dp, Real a, Real r2, Real& t0, Real& t1) {
    const Real cx = w.y() * dp.z() - w.z() * dp.y(), cy = w.z() * dp.x() - w.x() * dp.z(),
               cz = w.x() * dp.y() - w.y() * dp.x();
    const Real disc = a * r2 - (cx * cx + cy * cy + cz * cz);
    if (!(disc > 0)) return false;
    const Real inv = 1 / a, mid = -w.dot(dp) * inv, half = std::sqrt(disc) * inv;
    t0 = mid - half;
    t1 = mid + half;
    return true;
}

/// Least of |w + t dp|^2 over the finite interval [lo, hi].
Real leastSquaredDistance(const Vec3& w, const Vec3& dp, Real lo, Real hi) {
    Real a = dp.squaredNorm();
    Real t = a > 0 ? std::min(hi, std::max(lo, -w.dot(dp) / a)) : lo;
    return (w + t * dp).squaredNorm();
}

Real cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

/// True if x lies in the polygon pts[0, n) of the plane: the crossing-number test of
/// PolygonSkeleton::projectsInside.
bool insidePlanePolygon(const Vec2* pts, std::size_t n, const Vec2& x) {
    bool inside = false;
    Vec2 pj = pts[n - 1];
    for (std::size_t i = 0; i < n; ++i) {
        const Vec2& pi = pts[i];
        if ((pi.y() > x.y()) != (pj.y() > x.y())) {
            Real xs = pi.x() + (pj.x() - pi.x()) * ((x.y() - pi.y()) / (pj.y() - pi.y()));
            if (x.x() < xs) inside = !inside;
        }
        pj = pi;
    }
    return inside;
}

}  // namespace

void RaySpans::consider(std::uint32_t gi, std::uint32_t m) {
    const detail::Tape& tape = *m_program.data().tapes[0];
    const detail::PrimGroup& g = tape.prims[gi];
    const Vec3& og = m_rays[gi].o;
    const Vec3& dg = m_rays[gi].d;
    const Real tMin = m_tMin, tMax = m_tMax;
    // One piece of a primitive's squared distance along the ray, |w + t dp|^2 on
    // [lo, hi]: its part inside the support |w + t dp|^2 < r2 becomes an entry. The ends
    // need no great accuracy: a polynomial kernel vanishes to order k at the support's edge.
    auto addPiece = [&](const Vec3& w, const Vec3& dp, Real lo, Real hi, Real r2) {
        lo = std::max(lo, tMin);
        hi = std::min(hi, tMax);
        if (!(lo < hi)) return;
        Real a = dp.squaredNorm();
        Real t0, t1;
        if (a == 0) {
            if (!(w.squaredNorm() < r2)) return;
            t0 = lo;
            t1 = hi;
        } else {
            if (!ballInterval(w, dp, a, r2, t0, t1)) return;
            t0 = std::max(t0, lo);
            t1 = std::min(t1, hi);
        }
        if (!(t0 < t1)) return;
        m_entries.push_back(Entry{t0, t1, gi, m, w, dp});
        pushPending(std::uint32_t(m_entries.size() - 1));
    };
    // A filled convex polygon (a triangle included): the closest feature (the face, an edge,
    // a vertex) changes only where the ray crosses the plane through an edge along the
    // normal, or the planes normal to an edge at its ends (the Voronoi regions' walls).
    auto convexPolygonPieces = [&](const Vec3* v, int n, const Vec3& nrm, Real r2) {
        // Up to 3 cuts per edge and each edge's outward normal in its plane, in scratch that
        // grows to the largest polygon and then stays
        if (m_cuts.size() < std::size_t(3 * n + 2)) m_cuts.resize(std::size_t(3 * n + 2));
        if (m_edgeOut.size() < std::size_t(n)) m_edgeOut.resize(std::size_t(n));
        Real* cuts = m_cuts.data();
        Vec3* outs = m_edgeOut.data();
        // Outward is away from the centroid
        Vec3 centroid = Vec3::Zero();
        for (int i = 0; i < n; ++i) centroid += v[i];
        centroid /= n;
        int nc = 0;
        cuts[nc++] = tMin;
        auto cut = [&](const Vec3& p, const Vec3& normal) {
            Real dn = dg.dot(normal);
            if (dn == 0) return;
            Real tc = (p - og).dot(normal) / dn;
            if (tc > tMin && tc < tMax) cuts[nc++] = tc;
        };
        for (int i = 0; i < n; ++i) {
            const Vec3& p = v[i];
            const Vec3& q = v[(i + 1) % n];
            Vec3 e = q - p;
            outs[i] = e.cross(nrm);
            if (outs[i].dot(centroid - p) > 0) outs[i] = -outs[i];
            cut(p, outs[i]);
            cut(p, e);
            cut(q, e);
        }
        for (int i = 2; i < nc; ++i)  // insertion sort of the cuts
            for (int j = i; j > 1 && cuts[j] < cuts[j - 1]; --j) std::swap(cuts[j], cuts[j - 1]);
        cuts[nc++] = tMax;
        for (int k = 0; k + 1 < nc; ++k) {
            Real lo = cuts[k], hi = cuts[k + 1];
            if (!(hi > lo)) continue;
            Vec3 x = og + insidePiece(lo, hi) * dg;
            // Face region: inside every edge's plane
            bool inside = true;
            for (int i = 0; i < n && inside; ++i) inside = (x - v[i]).dot(outs[i]) <= 0;
            if (inside) {
                Real h0 = nrm.dot(og - v[0]), hd = nrm.dot(dg);
                addPiece(h0 * nrm, hd * nrm, lo, hi, r2);
                continue;
            }
            // Otherwise the nearest edge, or one of its ends
            int best = 0;
            Real bestD = kInfinity, bestL = 0;
            for (int i = 0; i < n; ++i) {
                Vec3 e = v[(i + 1) % n] - v[i];
                Real l = std::min(Real(1), std::max(Real(0), (x - v[i]).dot(e) / e.squaredNorm()));
                Real dd = (x - v[i] - l * e).squaredNorm();
                if (dd < bestD) {
                    bestD = dd;
                    best = i;
                    bestL = l;
                }
            }
            const Vec3& p = v[best];
            const Vec3& q = v[(best + 1) % n];
            if (bestL <= 0) {
                addPiece(og - p, dg, lo, hi, r2);
            } else if (bestL >= 1) {
                addPiece(og - q, dg, lo, hi, r2);
            } else {
                Vec3 eh = (q - p).normalized();
                Vec3 w = og - p;
                addPiece(w - w.dot(eh) * eh, dg - dg.dot(eh) * eh, lo, hi, r2);
            }
        }
    };
    Real r2 = g.uCut[m] / g.invR2[m];
    // The pieces of each skeleton on the exact allow-list (kExactRaySkeletons)
    auto pieces = [&](const auto& sk) {
        using S = std::decay_t<decltype(sk)>;
        if constexpr (std::is_same_v<S, PointSkeleton>) {
            addPiece(og - sk.center, dg, tMin, tMax, r2);
        } else if constexpr (std::is_same_v<S, SegmentSkeleton>) {
            // Closest point: a for s < 0, b for s > 1, the line between; s is linear in t
            const SegmentSkeleton& sg = sk;
            Vec3 e = sg.b - sg.a, wa = og - sg.a;
            Real l2 = e.squaredNorm(), de = dg.dot(e), we = wa.dot(e);
            Vec3 eh = e / std::sqrt(l2);
            Vec3 wPerp = wa - wa.dot(eh) * eh, dPerp = dg - dg.dot(eh) * eh;
            if (de == 0) {
                Real sv = we / l2;
                if (sv < 0) addPiece(wa, dg, tMin, tMax, r2);
                else if (sv > 1) addPiece(og - sg.b, dg, tMin, tMax, r2);
                else addPiece(wPerp, dPerp, tMin, tMax, r2);
                return;
            }
            Real tA = -we / de, tB = (l2 - we) / de;  // s = 0 and s = 1
            if (de > 0) {
                addPiece(wa, dg, -kInfinity, tA, r2);
                addPiece(wPerp, dPerp, tA, tB, r2);
                addPiece(og - sg.b, dg, tB, kInfinity, r2);
            } else {
                addPiece(og - sg.b, dg, -kInfinity, tB, r2);
                addPiece(wPerp, dPerp, tB, tA, r2);
                addPiece(wa, dg, tA, kInfinity, r2);
            }
        } else if constexpr (std::is_same_v<S, BoxSkeleton>) {
            // Each axis is clamped below lo, above hi, or free: breakpoints where the ray
            // crosses the six planes; on each piece d^2 = |w + t dp| over the clamped axes
            const BoxSkeleton& bx = sk;
            Real cuts[8];
            int nc = 0;
            cuts[nc++] = tMin;
            for (int i = 0; i < 3; ++i) {
                if (dg[i] == 0) continue;
                for (Real plane : {bx.lo[i], bx.hi[i]}) {
                    Real tc = (plane - og[i]) / dg[i];
                    if (tc > tMin && tc < tMax) cuts[nc++] = tc;
                }
            }
            for (int i = 2; i < nc; ++i)  // insertion sort of at most 6 cuts
                for (int j = i; j > 1 && cuts[j] < cuts[j - 1]; --j) std::swap(cuts[j], cuts[j - 1]);
            cuts[nc++] = tMax;
            for (int k = 0; k + 1 < nc; ++k) {
                Real lo = cuts[k], hi = cuts[k + 1];
                if (!(hi > lo)) continue;
                Real mid = insidePiece(lo, hi);
                Vec3 w = Vec3::Zero(), dp = Vec3::Zero();
                for (int i = 0; i < 3; ++i) {
                    Real x = og[i] + mid * dg[i];
                    if (x < bx.lo[i]) {
                        w[i] = og[i] - bx.lo[i];
                        dp[i] = dg[i];
                    } else if (x > bx.hi[i]) {
                        w[i] = og[i] - bx.hi[i];
                        dp[i] = dg[i];
                    }
                }
                addPiece(w, dp, lo, hi, r2);
            }
        } else if constexpr (std::is_same_v<S, TriangleSkeleton>) {
            const TriangleSkeleton& tr = sk;
            const Vec3 v[3] = {tr.a, tr.b, tr.c};
            convexPolygonPieces(v, 3, (tr.b - tr.a).cross(tr.c - tr.a).normalized(), r2);
        } else if constexpr (std::is_same_v<S, PolygonSkeleton>) {
            const PolygonSkeleton& poly = sk;
            if (poly.convex) {
                convexPolygonPieces(poly.vertices.data(), int(poly.vertices.size()), poly.normal, r2);
            } else {
                nonConvexPolygonPieces(poly, og, dg, tMin, tMax, r2);
                for (const Piece& pc : m_pieces) addPiece(pc.w, pc.dp, pc.lo, pc.hi, r2);
            }
        } else {
            static_assert(!sizeof(S*), "a skeleton on the exact allow-list needs its pieces here");
        }
    };
    std::uint32_t si = g.skelIndex[m];
    visitSkeletonType(g.skel[m], [&](auto kind) {
        using S = typename decltype(kind)::type;
        if constexpr (kExactRaySkeletons.contains(skeletonTypeOf<S>)) pieces(g.table<S>()[si]);
    });
}

void RaySpans::emitPiece(std::int64_t key, const Vec3& w, const Vec3& dp, Real lo, Real hi) {
    if (!(hi > lo)) return;
    if (key == m_lastKey && !m_pieces.empty() && m_pieces.back().hi == lo) {
        m_pieces.back().hi = hi;  // the same feature goes on: the same w and dp
        return;
    }
    m_pieces.push_back(Piece{w, dp, lo, hi});
    m_lastKey = key;
}

void RaySpans::nonConvexPolygonPieces(const PolygonSkeleton& poly, const Vec3& og, const Vec3& dg,
                                      Real tMin, Real tMax, Real r2) {
    m_pieces.clear();
    m_lastKey = -2;
    const std::vector<Vec3>& v = poly.vertices;
    const std::size_t n = v.size();
    if (n < 3) return;
    const Real a = dg.squaredNorm();
    if (a == 0) {  // a standing ray: one distance
        Vec3 q;
        poly.distanceSquared(og, q);
        emitPiece(0, og - q, Vec3::Zero(), tMin, tMax);
        return;
    }
    // Only the part of the ray within reach of the polygon's bounding sphere can enter the
    // support; clipping to it also keeps every parameter below finite
    const AABB bb = poly.bounds();
    const Vec3 oc = og - 0.5 * (bb.lo + bb.hi);
    const Real reach = (0.5 * (bb.hi - bb.lo).norm() + std::sqrt(r2)) * (1 + 1e-6);
    Real t0, t1;
    if (!ballInterval(oc, dg, a, reach * reach, t0, t1)) return;
    const Real lo = std::max(t0, tMin), hi = std::min(t1, tMax);
    if (!(lo < hi)) return;
    // The plane frame, relative to the first vertex
    m_polyPlane.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 r = v[i] - v[0];
        m_polyPlane[i] = Vec2(poly.u.dot(r), poly.v.dot(r));
    }
    const Vec2* P = m_polyPlane.data();
    const Vec3 r0 = og - v[0];
    const Vec2 x0(poly.u.dot(r0), poly.v.dot(r0)), d2(poly.u.dot(dg), poly.v.dot(dg));
    // Whether the ray projects inside changes only where it crosses the plane through an edge
    // along the normal over the edge itself (crossings of the edge's line beyond its ends
    // change nothing and are skipped, with a margin for rounding). Each interval between
    // those cuts is inside or outside as its midpoint is: near an edge either answer is
    // right up to rounding, as height and edge distance agree on the edge's plane.
    m_cuts.clear();
    m_cuts.push_back(lo);
    for (std::size_t i = 0; i < n; ++i) {
        const Vec2& p = P[i];
        const Vec2 e = P[(i + 1) % n] - p;
        Real den = cross2(d2, e);
        if (den == 0) continue;
        Real tc = cross2(p - x0, e) / den;
        if (!(tc > lo && tc < hi)) continue;
        Real lam = (x0 + tc * d2 - p).dot(e) / e.squaredNorm();
        if (lam > -0.01 && lam < 1.01) m_cuts.push_back(tc);
    }
    std::sort(m_cuts.begin() + 1, m_cuts.end());
    m_cuts.push_back(hi);
    const Real h0 = poly.normal.dot(r0), hd = poly.normal.dot(dg);
    auto stretch = [&](Real sLo, Real sHi, bool inside) {
        if (inside) emitPiece(-1, h0 * poly.normal, hd * poly.normal, sLo, sHi);
        else edgeEnvelopePieces(poly, og, dg, sLo, sHi, r2);
    };
    Real runLo = lo;
    int runInside = -1;  // unknown until the first interval
    for (std::size_t k = 0; k + 1 < m_cuts.size(); ++k) {
        const Real ca = m_cuts[k], cb = m_cuts[k + 1];
        if (!(cb > ca)) continue;
        const int inside = insidePlanePolygon(P, n, x0 + (0.5 * (ca + cb)) * d2) ? 1 : 0;
        if (runInside < 0) {
            runInside = inside;
        } else if (inside != runInside) {
            stretch(runLo, ca, runInside == 1);
            runLo = ca;
            runInside = inside;
        }
    }
    if (runInside >= 0) stretch(runLo, hi, runInside == 1);
}

void RaySpans::edgeEnvelopePieces(const PolygonSkeleton& poly, const Vec3& og, const Vec3& dg, Real lo,
                                  Real hi, Real r2) {
    const std::vector<Vec3>& v = poly.vertices;
    const std::uint32_t n = std::uint32_t(v.size());
    // The edges that can come within the support on [lo, hi]: the distance to an edge is at
    // least the distance to its line. Each one's closest point moves from one end to the
    // interior to the other end where the ray crosses the planes normal to the edge at its
    // ends: those are the cuts.
    m_polyEdges.clear();
    m_edgeCuts.clear();
    m_edgeCuts.push_back(lo);
    for (std::uint32_t i = 0; i < n; ++i) {
        const Vec3& p = v[i];
        const Vec3 e = v[(i + 1) % n] - p;
        const Real l2 = e.squaredNorm();
        const Vec3 eh = e / std::sqrt(l2);
        const Vec3 wa = og - p;
        PolygonEdge pe{i, wa - wa.dot(eh) * eh, dg - dg.dot(eh) * eh, wa.dot(e), dg.dot(e), l2};
        if (!(leastSquaredDistance(pe.wPerp, pe.dPerp, lo, hi) < r2)) continue;
        m_polyEdges.push_back(pe);
        if (pe.de == 0) continue;
        for (Real tc : {-pe.we / pe.de, (l2 - pe.we) / pe.de})
            if (tc > lo && tc < hi) m_edgeCuts.push_back(tc);
    }
    if (m_polyEdges.empty()) return;
    std::sort(m_edgeCuts.begin() + 1, m_edgeCuts.end());
    m_edgeCuts.push_back(hi);
    for (std::size_t ci = 0; ci + 1 < m_edgeCuts.size(); ++ci) {
        const Real a = m_edgeCuts[ci], b = m_edgeCuts[ci + 1];
        if (!(b > a)) continue;
        // Every edge's closest feature on [a, b] (the one at the midpoint: a cut separates
        // any two), as a quadratic in s = t - tRef. A vertex is dropped where an edge at it
        // has its interior as feature (that edge is at least as near everywhere, and touches
        // the vertex's distance tangentially at the cut), or kept once if both edges have it;
        // features that stay outside the support on [a, b] are dropped too (where the
        // envelope is below r2 they are not it).
        const Real tRef = 0.5 * (a + b);
        const std::size_t ne = m_polyEdges.size();
        auto feature = [&](const PolygonEdge& pe) {  // 0: from vertex, 1: interior, 2: to vertex
            const Real lam = (pe.we + tRef * pe.de) / pe.l2;
            return lam <= 0 ? 0 : lam >= 1 ? 2 : 1;
        };
        m_quadratics.clear();
        for (std::size_t ei = 0; ei < ne; ++ei) {
            const PolygonEdge& pe = m_polyEdges[ei];
            const int f = feature(pe);
            EdgeQuadratic q;
            if (f == 1) {
                q.key = 2 * std::int64_t(pe.index) + 1;
                q.w = pe.wPerp;
                q.dp = pe.dPerp;
            } else {
                // The other edge at the vertex, if it reaches the support: kept edges are in
                // index order, so it is the neighbour in the list
                const PolygonEdge& other = m_polyEdges[f == 0 ? (ei + ne - 1) % ne : (ei + 1) % ne];
                const std::uint32_t vi = f == 0 ? pe.index : (pe.index + 1) % n;
                const bool adjacent = f == 0 ? (other.index + 1) % n == pe.index : (pe.index + 1) % n == other.index;
                if (adjacent && ne > 1) {
                    const int fo = feature(other);
                    if (fo == 1) continue;              // its interior is nearer
                    if (f == 0 && fo == 2) continue;    // the same vertex: the other edge keeps it
                }
                q.key = 2 * std::int64_t(vi);
                q.w = og - v[vi];
                q.dp = dg;
            }
            if (!(leastSquaredDistance(q.w, q.dp, a, b) < r2)) continue;
            const Vec3 wr = q.w + tRef * q.dp;
            q.a = q.dp.squaredNorm();
            q.b = 2 * wr.dot(q.dp);
            q.c = wr.squaredNorm();
            m_quadratics.push_back(q);
        }
        const std::size_t k = m_quadratics.size();
        const EdgeQuadratic* Q = m_quadratics.data();
        if (k == 0) continue;
        if (k == 1) {
            emitPiece(Q[0].key, Q[0].w, Q[0].dp, a, b);
            continue;
        }
        // The lower envelope by a sweep in s over [a - tRef, b - tRef]: the lowest feature
        // just after s holds until the earliest root beyond s of its difference with another
        // one, where that one goes below. Near such a crossing the two quadratics agree to
        // within rounding, so a breakpoint misplaced by rounding costs only rounding in the
        // value. Likewise comparisons within the noise level nu0 of the values (nu0 / L of
        // the slopes, nu0 / L^2 of the curvatures, L the interval's length) may go either way
        // at a cost of order nu0: M bounds every quadratic and its terms on the interval, W the
        // terms that cancel in w + tRef dp (whose rounding every evaluation of d^2 shares).
        const Real L = b - a;
        Real M = 0, W = 0;
        for (std::size_t i = 0; i < k; ++i) {
            M = std::max(M, Q[i].c + 0.5 * L * std::fabs(Q[i].b) + 0.25 * L * L * Q[i].a);
            W = std::max(W, Q[i].w.norm() + (std::fabs(tRef) + L) * std::sqrt(Q[i].a));
        }
        const Real nu0 = 64 * kMachineEpsilon * (M + W * std::sqrt(M)), nu1 = nu0 / L, nu2 = nu1 / L;
        // q_j clearly below q_c just after s: by value, else slope, else curvature
        auto below = [&](std::size_t j, std::size_t c, Real s) {
            const Real da = Q[j].a - Q[c].a, db = Q[j].b - Q[c].b, dc = Q[j].c - Q[c].c;
            const Real val = (da * s + db) * s + dc;
            if (val < -nu0) return true;
            if (val > nu0) return false;
            const Real slope = 2 * da * s + db;
            if (slope < -nu1) return true;
            if (slope > nu1) return false;
            return da < -nu2;
        };
        // The lowest just after s, starting from c (below is antisymmetric, so a chain of
        // switches is short; it is bounded all the same)
        auto settle = [&](std::size_t c, Real s) {
            for (std::size_t pass = 0; pass <= k; ++pass) {
                bool moved = false;
                for (std::size_t j = 0; j < k; ++j) {
                    if (j != c && below(j, c, s)) {
                        c = j;
                        moved = true;
                    }
                }
                if (!moved) break;
            }
            return c;
        };
        // The earliest root beyond s where q_j - q_c turns negative, or infinity. The roots
        // are those of the difference taken in index order, so both edges of a pair see the
        // same ones.
        auto crossing = [&](std::size_t j, std::size_t c, Real s) {
            const std::size_t i0 = std::min(j, c), i1 = std::max(j, c);
            const Real ca = Q[i1].a - Q[i0].a, cb = Q[i1].b - Q[i0].b, cc = Q[i1].c - Q[i0].c;
            Real r0, r1;
            if (solveQuadratic(ca, cb, cc, r0, r1) == 0) return kInfinity;
            const Real sgn = j == i1 ? 1 : -1;  // q_j - q_c = sgn (q_i1 - q_i0)
            Real r;
            if (ca == 0) {
                if (!(sgn * cb < 0)) return kInfinity;  // linear, not decreasing
                r = r0;
            } else if (sgn * ca > 0) {
                if (!(r0 < r1)) return kInfinity;  // a tangency from above
                r = r0;                            // negative between the roots
            } else {
                r = r1;  // negative beyond the roots
            }
            return r > s ? r : kInfinity;
        };
        std::size_t cur = settle(0, a - tRef);
        Real s = a - tRef, tPrev = a;
        // A lower envelope of k quadratics, each pair crossing at most twice, has at most
        // 2k - 1 pieces; the bound guards against rounding making a loop of it
        for (std::size_t iter = 0;; ++iter) {
            Real next = kInfinity;
            std::size_t who = k;
            if (iter < 4 * k + 8) {
                for (std::size_t j = 0; j < k; ++j) {
                    if (j == cur) continue;
                    const Real sj = crossing(j, cur, s);
                    if (sj < next) {
                        next = sj;
                        who = j;
                    }
                }
            }
            const Real t = who == k ? b : std::min(b, std::max(tPrev, tRef + next));
            emitPiece(Q[cur].key, Q[cur].w, Q[cur].dp, tPrev, t);
            if (!(t < b)) break;
            tPrev = t;
            s = next;
            cur = settle(who, s);
        }
    }
}

void RaySpans::begin(const Vec3& o, const Vec3& d, Real tMin, Real tMax) {
    const detail::Tape& tape = *m_program.data().tapes[0];
    m_entries.clear();
    m_pending.clear();
    m_nodes.clear();
    m_active.clear();
    m_opened = 0;
    m_t = tMin;
    m_tMin = tMin;
    m_tMax = tMax;
    m_rays.resize(tape.prims.size());
    for (std::uint32_t gi = 0; gi < tape.prims.size(); ++gi) {
        const detail::PrimGroup& g = tape.prims[gi];
        GroupRay& r = m_rays[gi];
        r.o = g.frame == 0 ? o : tape.frames[g.frame].localFromTape.apply(o);
        r.d = g.frame == 0 ? d : Vec3(tape.frames[g.frame].localFromTape.A * d);
        // A component below 2^-1023 (zero included) has no finite inverse: its slab is the
        // whole line or nothing
        r.parallel = 0;
        for (int i = 0; i < 3; ++i) {
            bool parallel = std::fabs(r.d[i]) < std::numeric_limits<Real>::min() / 2;
            r.invD[i] = parallel ? std::copysign(kInfinity, r.d[i]) : 1 / r.d[i];
            r.parallel |= unsigned(parallel) << i;
        }
        if (g.bvh.empty()) {
            for (std::uint32_t m = 0; m < g.size(); ++m) consider(gi, m);
            continue;
        }
        Real t0 = tMin, t1 = tMax;
        if ((r.parallel == 0 ? slab(g.bvh.nodes[0].box, r.o, r.invD, t0, t1)
                             : slabParallel(g.bvh.nodes[0].box, r.o, r.invD, r.parallel, t0, t1))) {
            pushNode(Node{t0, gi, 0});
        }
    }
}

void RaySpans::open() {
    std::pop_heap(m_nodes.begin(), m_nodes.end(), laterNode);
    Node nd = m_nodes.back();
    m_nodes.pop_back();
    // Rays parallel to a slab (rare) take the slab test that handles it, chosen once per node
    if (m_rays[nd.group].parallel != 0)
        descend<true>(nd);
    else
        descend<false>(nd);
}

template <bool kParallel>
void RaySpans::descend(Node nd) {
    const detail::Bvh& bvh = m_program.data().tapes[0]->prims[nd.group].bvh;
    const GroupRay& r = m_rays[nd.group];
    for (;;) {
        ++m_opened;
        const detail::Bvh::Node& node = bvh.nodes[nd.node];
        if (node.count > 0) {
            for (std::uint32_t i = 0; i < node.count; ++i) consider(nd.group, bvh.items[node.first + i]);
            return;
        }
        // Queue the children the ray enters; descend straight into the nearer one while it
        // is still the nearest unopened node (what popping it would give, without the queue)
        Node kids[2];
        int nk = 0;
        for (std::uint32_t child : {nd.node + 1, node.first}) {
            Real t0 = m_tMin, t1 = m_tMax;
            const AABB& box = bvh.nodes[child].box;
            bool enters = kParallel ? slabParallel(box, r.o, r.invD, r.parallel, t0, t1)
                                    : slab(box, r.o, r.invD, t0, t1);
            if (enters) kids[nk++] = Node{t0, nd.group, child};
        }
        if (nk == 0) return;
        if (nk == 2 && kids[1].tNear < kids[0].tNear) std::swap(kids[0], kids[1]);
        if (nk == 2) pushNode(kids[1]);
        if (!m_nodes.empty() && m_nodes.front().tNear < kids[0].tNear) {
            pushNode(kids[0]);
            return;
        }
        nd = kids[0];
    }
}

void RaySpans::pushNode(const Node& n) {
    m_nodes.push_back(n);
    std::push_heap(m_nodes.begin(), m_nodes.end(), laterNode);
}

void RaySpans::pushPending(std::uint32_t e) {
    m_pending.push_back(e);
    std::push_heap(m_pending.begin(), m_pending.end(), [this](std::uint32_t a, std::uint32_t b) {
        return m_entries[a].te > m_entries[b].te;
    });
}

std::uint32_t RaySpans::popPending() {
    std::pop_heap(m_pending.begin(), m_pending.end(), [this](std::uint32_t a, std::uint32_t b) {
        return m_entries[a].te > m_entries[b].te;
    });
    std::uint32_t e = m_pending.back();
    m_pending.pop_back();
    return e;
}

Real RaySpans::pendingEntry() const {
    return m_pending.empty() ? kInfinity : m_entries[m_pending.front()].te;
}

bool RaySpans::next(PolynomialSpan& span) {
    const detail::ProgramData& pd = m_program.data();
    const detail::Tape& tape = *pd.tapes[0];
    for (;;) {
        // Invariant: every piece starting before the frontier (the nearest unopened node's
        // entry parameter) has been found. A span is returned only up to the frontier.
        const Real frontier = m_nodes.empty() ? kInfinity : m_nodes.front().tNear;
        if (m_active.empty()) {
            if (m_pending.empty() && m_nodes.empty()) return false;
            Real te = pendingEntry();
            if (te > frontier) {  // a node may hold an earlier piece
                open();
                continue;
            }
            m_t = std::max(m_t, te);
        }
        if (frontier <= m_t) {
            open();
            continue;
        }
        // Enter every piece that starts at the current t (one found late, within rounding of
        // its node's box, enters here too); leave those that ended
        while (!m_pending.empty() && m_entries[m_pending.front()].te <= m_t) m_active.push_back(popPending());
        for (std::size_t i = 0; i < m_active.size();) {
            if (m_entries[m_active[i]].tx <= m_t) {
                m_active[i] = m_active.back();
                m_active.pop_back();
            } else {
                ++i;
            }
        }
        if (m_active.empty()) continue;
        // The span ends at the next entry or exit
        Real t = m_t, t1 = pendingEntry();
        for (std::uint32_t ei : m_active) t1 = std::min(t1, m_entries[ei].tx);
        if (frontier < t1) {  // an unopened node may start a piece before t1
            open();
            continue;
        }
        m_t = t1;
        if (!(t1 > t)) continue;
        // Sum the active primitives' polynomials in s = t' - tc about the span's midpoint
        span.t0 = t;
        span.t1 = t1;
        span.tc = std::isfinite(t1) ? 0.5 * (t + t1) : t;
        const Real h = std::isfinite(t1) ? std::max(span.tc - t, t1 - span.tc) : kInfinity;
        span.magnitude = 0;
        span.degree = 0;
        span.active = int(m_active.size());
        std::fill(span.c, span.c + PolynomialSpan::kMaxDegree + 1, Real(0));
        for (std::uint32_t ei : m_active) {
            const Entry& en = m_entries[ei];
            const detail::PrimGroup& g = tape.prims[en.group];
            const KernelPolynomial& kp =
                m_kernelPolys[m_kernelBase[en.group] + g.kernel[en.member]];
            const Real* kc = kp.c;
            const int nk = kp.n;
            if (nk <= 0) continue;  // not reached: isPiecewisePolynomial checked the kernels
            // u(s) = A s^2 + B s + C with w = w0 + tc d, over R^2
            Vec3 w = en.w0 + span.tc * en.d;
            Real invR2 = g.invR2[en.member];
            Real A = en.d.squaredNorm() * invR2, B = 2 * w.dot(en.d) * invR2,
                 C = w.squaredNorm() * invR2;
            // Horner in polynomial arithmetic: P = (((c_n) u + c_{n-1}) u + ...) + c_0
            Real p[PolynomialSpan::kMaxDegree + 1];
            int deg = 0;
            p[0] = kc[nk - 1];
            for (int i = nk - 2; i >= 0; --i) {
                // p <- p * (C + B s + A s^2) + kc[i] in place, from the top coefficient down
                // (each new one reads only old ones at or below its index), each summed from 0
                // in the order of the terms' degree in s: A p[j - 2], B p[j - 1], C p[j]
                for (int j = deg + 2; j >= 0; --j) {
                    Real v = 0;
                    if (j >= 2 && j - 2 <= deg) v += p[j - 2] * A;
                    if (j >= 1 && j - 1 <= deg) v += p[j - 1] * B;
                    if (j <= deg) v += p[j] * C;
                    p[j] = v;
                }
                deg += 2;
                p[0] += kc[i];
            }
            Real s = g.strength[en.member];
            for (int j = 0; j <= deg; ++j) span.c[j] += s * p[j];
            const Real U = (A * h + std::fabs(B)) * h + C;
            Real km = std::fabs(kc[nk - 1]);
            for (int i = nk - 2; i >= 0; --i) km = km * U + std::fabs(kc[i]);
            span.magnitude += std::fabs(s) * km;
            span.degree = std::max(span.degree, deg);
        }
        span.c[0] -= pd.params.iso;
        return true;
    }
    return false;
}

}  // namespace blobtree
