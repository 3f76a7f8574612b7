#include <blobtree/tree/ray_spans.h>

#include "program_data.h"

#include <algorithm>

namespace blobtree {

bool isPiecewisePolynomial(const Program& program) {
    const detail::ProgramData& d = program.data();
    if (d.tapes.size() != 1) return false;
    const detail::Tape& t = *d.tapes[0];
    for (const detail::Clause& c : t.clauses) {
        if (c.op != detail::Op::Prims && c.op != detail::Op::Add && c.op != detail::Op::Const &&
            c.op != detail::Op::Copy)
            return false;
    }
    int degree = 0;
    for (const detail::PrimGroup& g : t.prims) {
        if (g.op != detail::GroupOp::Sum) return false;
        for (std::size_t m = 0; m < g.size(); ++m)
            if (g.skel[m] != SkeletonType::Point) return false;
        for (const Kernel& k : g.kernels) {
            if (!k.isPolynomial()) return false;
            Real c[17];
            degree = std::max(degree, 2 * (k.polynomialCoefficients(c) - 1));
        }
    }
    return degree <= PolynomialSpan::kMaxDegree;
}

RaySpans::RaySpans(const Program& program) : m_program(program) {}

namespace {

/// Slab test of the ray against a box (NaN-safe: a NaN slab never narrows the interval).
bool slab(const AABB& b, const Vec3& o, const Vec3& invD, Real& t0, Real& t1) {
    for (int i = 0; i < 3; ++i) {
        Real tNear = (b.lo[i] - o[i]) * invD[i];
        Real tFar = (b.hi[i] - o[i]) * invD[i];
        if (tNear > tFar) std::swap(tNear, tFar);
        tFar *= 1 + 2 * gamma(3);
        t0 = tNear > t0 ? tNear : t0;
        t1 = tFar < t1 ? tFar : t1;
        if (t0 > t1) return false;
    }
    return true;
}

}  // namespace

void RaySpans::begin(const Vec3& o, const Vec3& d, Real tMin, Real tMax) {
    const detail::ProgramData& pd = m_program.data();
    const detail::Tape& tape = *pd.tapes[0];
    m_entries.clear();
    m_active.clear();
    m_next = 0;
    m_t = tMin;
    for (std::uint32_t gi = 0; gi < tape.prims.size(); ++gi) {
        const detail::PrimGroup& g = tape.prims[gi];
        Vec3 og = g.frame == 0 ? o : tape.frames[g.frame].localFromTape.apply(o);
        Vec3 dg = g.frame == 0 ? d : Vec3(tape.frames[g.frame].localFromTape.A * d);
        Vec3 invD = dg.cwiseInverse();
        const Real a = dg.squaredNorm(), invA = 1 / a;
        auto consider = [&](std::uint32_t m) {
            // Support interval: |w + t dg|^2 < R^2 uCut, w = og - c. The ends need no great
            // accuracy: a polynomial kernel vanishes to order k at its support's edge.
            Vec3 w = og - g.points[g.skelIndex[m]];
            Real r2 = g.uCut[m] / g.invR2[m];
            Real hb = w.dot(dg);                       // half of b
            Real disc = hb * hb - a * (w.squaredNorm() - r2);  // quarter discriminant
            if (!(disc > 0)) return;
            Real root = std::sqrt(disc);
            Real t0 = std::max((-hb - root) * invA, tMin);
            Real t1 = std::min((-hb + root) * invA, tMax);
            if (!(t0 < t1)) return;
            m_entries.push_back(Entry{t0, t1, gi, m, w, dg});
        };
        if (g.bvh.empty()) {
            for (std::uint32_t m = 0; m < g.size(); ++m) consider(m);
            continue;
        }
        // BVH traversal with the slab test
        std::uint32_t stack[64];
        int sp = 0;
        std::uint32_t n = 0;
        for (;;) {
            const detail::Bvh::Node& node = g.bvh.nodes[n];
            Real t0 = tMin, t1 = tMax;
            if (slab(node.box, og, invD, t0, t1)) {
                if (node.count > 0) {
                    for (std::uint32_t i = 0; i < node.count; ++i) consider(g.bvh.items[node.first + i]);
                } else {
                    stack[sp++] = node.first;
                    n = n + 1;
                    continue;
                }
            }
            if (sp == 0) break;
            n = stack[--sp];
        }
    }
    // Sort by entry time (insertion sort: a ray crosses few supports)
    auto byEntry = [](const Entry& x, const Entry& y) { return x.te < y.te; };
    if (m_entries.size() <= 32) {
        for (std::size_t i = 1; i < m_entries.size(); ++i) {
            Entry e = m_entries[i];
            std::size_t j = i;
            for (; j > 0 && byEntry(e, m_entries[j - 1]); --j) m_entries[j] = m_entries[j - 1];
            m_entries[j] = e;
        }
    } else {
        std::sort(m_entries.begin(), m_entries.end(), byEntry);
    }
}

bool RaySpans::next(PolynomialSpan& span) {
    const detail::ProgramData& pd = m_program.data();
    const detail::Tape& tape = *pd.tapes[0];
    for (;;) {
        // Enter every support that starts at the current t; leave those that ended
        if (m_active.empty()) {
            if (m_next >= m_entries.size()) return false;
            m_t = std::max(m_t, m_entries[m_next].te);
        }
        while (m_next < m_entries.size() && m_entries[m_next].te <= m_t) m_active.push_back(std::uint32_t(m_next++));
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
        Real t = m_t, t1 = m_next < m_entries.size() ? m_entries[m_next].te : kInfinity;
        for (std::uint32_t ei : m_active) t1 = std::min(t1, m_entries[ei].tx);
        m_t = t1;
        if (!(t1 > t)) continue;
        // Sum the active primitives' polynomials in s = t' - t
        span.t0 = t;
        span.t1 = t1;
        span.degree = 0;
        span.active = int(m_active.size());
        std::fill(span.c, span.c + PolynomialSpan::kMaxDegree + 1, Real(0));
        for (std::uint32_t ei : m_active) {            const Entry& en = m_entries[ei];
            const detail::PrimGroup& g = tape.prims[en.group];
            const Kernel& k = g.kernels[g.kernel[en.member]];
            Real kc[17];
            int nk = k.polynomialCoefficients(kc);
            if (nk <= 0) continue;  // not reached: isPiecewisePolynomial checked the kernels
            // u(s) = (A s^2 + B s + C) / R^2 with w = w0 + t d
            Vec3 w = en.w0 + t * en.d;
            Real invR2 = g.invR2[en.member];
            Real A = en.d.squaredNorm() * invR2, B = 2 * w.dot(en.d) * invR2,
                 C = w.squaredNorm() * invR2;
            // Horner in polynomial arithmetic: P = (((c_n) u + c_{n-1}) u + ...) + c_0
            Real p[PolynomialSpan::kMaxDegree + 1];
            int deg = 0;
            p[0] = kc[nk - 1];
            for (int i = nk - 2; i >= 0; --i) {
                // p <- p * (C + B s + A s^2) + kc[i]
                Real q[PolynomialSpan::kMaxDegree + 1];
                std::fill(q, q + deg + 3, Real(0));
                for (int j = 0; j <= deg; ++j) {
                    q[j] += p[j] * C;
                    q[j + 1] += p[j] * B;
                    q[j + 2] += p[j] * A;
                }
                deg += 2;
                std::copy(q, q + deg + 1, p);
                p[0] += kc[i];
            }
            Real s = g.strength[en.member];
            for (int j = 0; j <= deg; ++j) span.c[j] += s * p[j];
            span.degree = std::max(span.degree, deg);
        }
        span.c[0] -= pd.params.iso;
        return true;
    }
    return false;
}

}  // namespace blobtree
