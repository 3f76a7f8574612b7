#include <blobtree/fields/roots.h>
#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/raymarch/csg_scene.h>
#include <blobtree/raymarch/slab.h>

#include <algorithm>
#include <cmath>

namespace blobtree {

// ---------------------------------------------------------------------------------------------
// Polynomial roots

namespace {

/// True if a function with values fa at a and fb at b > a has a root in (a, b] to report:
/// a strict sign change, or a zero at b reached from non-zero.
inline bool crossesIn(Real fa, Real fb) {
    return fb == 0 ? fa != 0 : ((fa < 0) != (fb < 0) && fa != 0);
}

/// The ratios C(k, i) / C(n, i), i <= k <= n <= kMaxDegree, of the Bernstein coefficients in
/// the power coefficients, each formed as the running product of (k - j) / (n - j), j < i.
class BernsteinRatios {
public:
    BernsteinRatios() {
        std::size_t at = 0;
        for (int n = 0; n <= kMax; ++n) {
            m_row[n][0] = at;
            for (int k = 0; k <= n; ++k) {
                m_row[n][k] = at;
                Real r = 1;
                for (int i = 0; i <= k; ++i) {
                    m_r[at++] = r;
                    if (i < k) r *= Real(k - i) / Real(n - i);
                }
            }
        }
    }
    /// C(k, i) / C(n, i) for i = 0..k.
    const Real* row(int n, int k) const { return m_r + m_row[n][k]; }

private:
    static constexpr int kMax = PolynomialSpan::kMaxDegree;
    static constexpr std::size_t kSize = (kMax + 1) * (kMax + 2) * (kMax + 3) / 6;
    Real m_r[kSize];
    std::size_t m_row[kMax + 1][kMax + 1] = {};
};

const BernsteinRatios& bernsteinRatios() {
    static const BernsteinRatios ratios;
    return ratios;
}

/// True if the polynomial sum c[i] s^i keeps one strict sign, by more than @p slack, between
/// 0 and L (either sign), proven from its Bernstein coefficients there (the polynomial is a
/// convex combination of them), each widened by a bound on its own rounding. False when unsure.
bool keepsSign(const Real* c, int n, Real L, Real slack) {
    // a_i = c_i L^i: the polynomial in x = s / L on [0, 1]
    Real a[PolynomialSpan::kMaxDegree + 1];
    Real p = 1;
    for (int i = 0; i <= n; ++i, p *= L) a[i] = c[i] * p;
    const Real g = gamma(4 * n + 8);  // powers, ratios and the sum, each term
    const BernsteinRatios& ratios = bernsteinRatios();
    // b_k = sum_{i <= k} C(k, i) / C(n, i) a_i and its terms' magnitude
    auto coefficient = [&](int k, Real& mag) {
        const Real* r = ratios.row(n, k);
        Real b = 0;
        mag = 0;
        for (int i = 0; i <= k; ++i) {
            b += r[i] * a[i];
            mag += std::fabs(r[i] * a[i]);
        }
        return b;
    };
    // The strict sign of b_k beyond its rounding and the slack, 0 if unsure
    auto signOf = [&](int k) {
        Real mag;
        Real b = coefficient(k, mag);
        if (!std::isfinite(b) || !std::isfinite(mag)) return 0;
        Real err = g * mag + slack;
        return b > err ? 1 : b < -err ? -1 : 0;
    };
    // The ends first (b_0 = a_0 and b_n are the values there): a sign change there is the
    // common way to fail
    const int sign = signOf(0);
    if (sign == 0 || signOf(n) != sign) return false;
    // Every |b_k - a_0| is at most M = sum_{i >= 1} |a_i| (the ratios are at most 1), and its
    // magnitude at most |a_0| + M: when |a_0| - M exceeds twice the widening that implies, all
    // keep a_0's sign beyond theirs (the margin covers the rounding of M and of this test)
    Real M = 0;
    for (int i = 1; i <= n; ++i) M += std::fabs(a[i]);
    if (std::isfinite(M) && std::fabs(a[0]) - M > 2 * (g * (std::fabs(a[0]) + M) + slack))
        return true;
    for (int k = 1; k < n; ++k)
        if (signOf(k) != sign) return false;
    return true;
}

}  // namespace

namespace {

/// polynomialRootsIn; with @p bracket, stops at the first root without refining it, its
/// monotone bracket (lo, hi] written to bracket[0], bracket[1] (a linear polynomial's root as
/// both) and to roots[0] the bracket's upper end.
int rootsIn(const Real* c, int n, Real a, Real b, Real* roots, bool firstOnly, Real* bracket) {
    while (n > 0 && c[n] == 0) --n;
    if (n <= 0 || !(a <= b)) return 0;
    if (n == 1) {
        Real r = -c[0] / c[1];
        if (r > a && r <= b) {
            roots[0] = r;
            if (bracket) bracket[0] = bracket[1] = r;
            return 1;
        }
        return 0;
    }
    // Critical points split [a, b] into monotone pieces
    Real dc[PolynomialSpan::kMaxDegree];
    for (int i = 0; i < n; ++i) dc[i] = (i + 1) * c[i + 1];
    Real crit[PolynomialSpan::kMaxDegree + 2];
    int nc = rootsIn(dc, n - 1, a, b, crit + 1, false, nullptr);
    crit[0] = a;
    crit[nc + 1] = b;
    int count = 0;
    auto p = [&](Real x, Real& f, Real& df) { evaluatePolynomialAndDerivative(c, n, x, f, df); };
    Real x0 = a, f0 = evaluatePolynomial(c, n, a);
    for (int i = 1; i <= nc + 1; ++i) {
        Real x1 = crit[i];
        if (!(x1 > x0)) continue;
        Real f1 = evaluatePolynomial(c, n, x1);
        if (crossesIn(f0, f1)) {
            if (bracket) {
                bracket[0] = x0;
                bracket[1] = roots[0] = x1;
                return 1;
            }
            // p is monotone on [x0, x1]: its root there, to the resolution of doubles
            roots[count++] = refineRoot(x0, x1, f0, f1, p, 0);
            if (firstOnly) return count;
        }
        x0 = x1;
        f0 = f1;
    }
    return count;
}

}  // namespace

int polynomialRootsIn(const Real* c, int n, Real a, Real b, Real* roots, bool firstOnly) {
    return rootsIn(c, n, a, b, roots, firstOnly, nullptr);
}

// ---------------------------------------------------------------------------------------------
// Intersector

BlobIntersector::BlobIntersector(const Program& program, const IntersectOptions& options)
    : BlobIntersector(program, options,
                      options.method == IntersectMethod::Auto ||
                              options.method == IntersectMethod::Exact
                          ? CsgScene::build(program)
                          : nullptr) {}

BlobIntersector::BlobIntersector(const Program& program, const IntersectOptions& options,
                                 std::shared_ptr<const CsgScene> csg)
    : m_program(program),
      m_options(options),
      m_eval(program),
      m_local(program),
      m_scale(program.scale()) {
    bool wantExact = options.method == IntersectMethod::Auto || options.method == IntersectMethod::Exact;
    // Rays are clipped to the solid's bounds; an unbounded solid to its modelled extent,
    // enlarged by its own size on every side.
    if (program.bounds().isFinite()) {
        m_clip = program.bounds();
    } else if (program.extent().isFinite()) {
        m_clip = program.extent().inflated(program.extent().diagonal());
        if (program.bounds().empty()) m_clip = AABB();
    }
    // Widen the clip so that no surface lies on it: a crossing at the clip's entry (a cube's
    // face, which is its own bounds) would be a zero of f at the start, which bracketing does
    // not report, and the CSG path marks interval ends on its range's ends as made by clipping.
    m_clip = widenedClip(m_clip);
    m_clipEmpty = m_clip.empty();
    if (wantExact && csg) {
        // A solid with neither bounds nor extent (only unbounded leaves): the CSG path traces
        // the whole ray, its leaves' tests being exact on any range; the others have nothing
        // to clip to.
        m_unclipped = !program.bounds().isFinite() && !program.extent().isFinite() &&
                      !program.bounds().empty();
        m_csg =
            std::make_unique<CsgTracer>(std::move(csg), options, m_unclipped ? nullptr : &m_clip);
    } else if (wantExact && isPiecewisePolynomial(program, options.exactSkeletons)) {
        m_exact = true;
        m_spans = std::make_unique<RaySpans>(program);
    }
}

BlobIntersector::~BlobIntersector() = default;

RayStats BlobIntersector::stats() const {
    RayStats s = m_stats;
    if (m_csg) {
        s.shapeTests = m_csg->shapeTests();
        s.evaluations += m_csg->blobEvaluations();
    }
    return s;
}

void BlobIntersector::resetStats() {
    m_stats = RayStats();
    if (m_csg) m_csg->resetStats();
}

Real BlobIntersector::field(Evaluator& eval, const Ray& ray, Real t) {
    ++m_stats.evaluations;
    return eval.value(ray.at(t)) - m_program.params().iso;
}

bool BlobIntersector::closestHit(const Ray& ray, Real tMin, Real tMax, BlobHit& hit) {
    return trace(ray, tMin, tMax, Mode::Closest, nullptr, &hit);
}

bool BlobIntersector::anyHit(const Ray& ray, Real tMin, Real tMax) {
    BlobHit h;
    return trace(ray, tMin, tMax, Mode::Any, nullptr, &h);
}

void BlobIntersector::allHits(const Ray& ray, Real tMin, Real tMax, std::vector<BlobHit>& hits) {
    hits.clear();
    BlobHit h;
    trace(ray, tMin, tMax, Mode::All, &hits, &h);
}

bool BlobIntersector::trace(const Ray& ray, Real tMin, Real tMax, Mode mode,
                            std::vector<BlobHit>* all, BlobHit* hit) {
    ++m_stats.rays;
    // A NaN or infinite component (the slab data's validity) or a zero direction hits nothing
    const RaySlabData slab(ray);
    if (!slab.valid || !(ray.d.squaredNorm() > 0)) return false;
    Real t0 = tMin, t1 = tMax;
    if (!m_unclipped && (m_clipEmpty || !intersectAABB(ray, slab, m_clip, tMin, tMax, t0, t1)))
        return false;
    // The CSG path (taken for the Auto and Exact methods only)
    static_assert(int(Mode::Closest) == int(CsgTracer::Query::Closest) &&
                  int(Mode::Any) == int(CsgTracer::Query::Any) &&
                  int(Mode::All) == int(CsgTracer::Query::All));
    if (m_csg) return m_csg->trace(ray, slab, t0, t1, tMin, tMax, CsgTracer::Query(mode), all, hit);
    switch (m_options.method) {
        case IntersectMethod::SphereTrace:
            return mode == Mode::All ? false : traceSphere(ray, t0, t1, hit);
        case IntersectMethod::FixedStep:
            return mode == Mode::All ? false : traceFixed(ray, t0, t1, hit);
        default: break;
    }
    bool found = m_exact ? traceExact(ray, t0, t1, mode, all, hit)
                         : traceGeneric(ray, t0, t1, mode, all, hit);
    if (!found) return false;
    // Only hits strictly inside (tMin, tMax) count
    if (mode == Mode::All) {
        all->erase(std::remove_if(all->begin(), all->end(),
                                  [&](const BlobHit& h) { return !(h.t > tMin && h.t < tMax); }),
                   all->end());
        for (BlobHit& h : *all) finish(ray, h);
        return !all->empty();
    }
    if (!(hit->t > tMin && hit->t < tMax)) return false;
    if (mode == Mode::Closest) finish(ray, *hit);
    return true;
}

bool BlobIntersector::traceExact(const Ray& ray, Real t0, Real t1, Mode mode,
                                 std::vector<BlobHit>* all, BlobHit* hit) {
    m_spans->begin(ray.o, ray.d, t0, t1);
    PolynomialSpan span;
    Real roots[PolynomialSpan::kMaxDegree];
    const Real want = m_options.tolerance * m_scale / ray.d.norm();
    bool found = false;
    while (m_spans->next(span)) {
        ++m_stats.spans;
        // The span's polynomial in s = t - tc on [t0 - tc, t1 - tc]; both halves keep the
        // sign of c[0] if they keep one
        const Real sLo = span.t0 - span.tc, sHi = span.t1 - span.tc, fieldError = span.errorBound();
        // The polynomial at the ends and the centre (c[0]): unless all three have one strict
        // sign, the halves cannot both keep one (the rounding of a value is below fieldError,
        // which keepsSign's margin exceeds)
        const Real fLo = evaluatePolynomial(span.c, span.degree, sLo),
                   fHi = evaluatePolynomial(span.c, span.degree, sHi), fc = span.c[0];
        const bool sameSign = (fLo > 0 && fc > 0 && fHi > 0) || (fLo < 0 && fc < 0 && fHi < 0);
        if (sameSign && keepsSign(span.c, span.degree, sLo, fieldError) &&
            keepsSign(span.c, span.degree, sHi, fieldError))
            continue;
        if (mode == Mode::Any) {
            // The field changes sign strictly inside the span if the ends' values do so beyond
            // their rounding: a crossing, wherever it lies
            const Real tm = 0.5 * (span.t0 + span.t1);
            if (((fLo < -fieldError && fHi > fieldError) ||
                 (fLo > fieldError && fHi < -fieldError)) &&
                tm > span.t0 && tm < span.t1) {
                hit->t = tm;
                hit->entering = fHi > fLo;
                return true;
            }
            // Else the first root's monotone bracket: inside (t0, t1) it holds the crossing
            // that refining would find
            Real bracket[2];
            if (rootsIn(span.c, span.degree, sLo, sHi, roots, true, bracket) == 0) continue;
            const Real lo = span.tc + bracket[0], hi = span.tc + bracket[1];
            if (lo > t0 && hi < t1 && lo <= hi) {
                hit->t = 0.5 * (lo + hi);
                hit->entering = fHi > fLo;
                return true;
            }
        }
        int n = polynomialRootsIn(span.c, span.degree, sLo, sHi, roots, mode != Mode::All);
        for (int i = 0; i < n; ++i) {
            BlobHit h;
            Real t = span.tc + roots[i];
            Real v, d;
            evaluatePolynomialAndDerivative(span.c, span.degree, roots[i], v, d);
            h.entering = d > 0;
            // The root's error from the polynomial's rounding: the span's bound on it over the
            // slope. Polish on the field itself only where that exceeds the requested
            // tolerance, in a bracket that holds the field's crossing if the slope holds.
            Real rootError = d != 0 ? fieldError / std::fabs(d) : kInfinity;  // a double root: polish
            h.t = t;
            h.p = ray.at(t);
            if (!(rootError <= want)) {
                Real w = std::max({want, 2 * rootError, 4 * kMachineEpsilon * std::fabs(t)});
                Real lo = std::max(t - w, span.t0), hi = std::min(t + w, span.t1);
                Real flo = field(ray, lo), fhi = field(ray, hi);
                if ((flo < 0) != (fhi < 0) && flo != 0 && fhi != 0) refine(ray, lo, flo, hi, fhi, h);
            }
            if (mode == Mode::All) {
                all->push_back(h);
            } else {
                *hit = h;
                return true;
            }
            found = true;
        }
    }
    return found;
}

bool BlobIntersector::traceGeneric(const Ray& ray, Real t0, Real t1, Mode mode,
                                   std::vector<BlobHit>* all, BlobHit* hit) {
    // Segments below an eighth of the scene's size get their own specialised program: the
    // bisection spends most of its work near the surface, where few primitives matter.
    Real specializeBelow = m_scale / 8;
    return bisect(m_eval, ray, t0, field(ray, t0), t1, field(ray, t1), specializeBelow, mode, all, hit);
}

bool BlobIntersector::bisect(Evaluator& eval, const Ray& ray, Real t0, Real f0, Real t1, Real f1,
                             Real specializeBelow, Mode mode, std::vector<BlobHit>* all,
                             BlobHit* hit) {
    struct Segment {
        Real a, b, fa, fb;
    };
    const Real iso = m_program.params().iso;
    const Real dn = ray.d.norm();
    const Real featureMin = m_options.minFeature * m_scale;
    const Real oMax = ray.o.cwiseAbs().maxCoeff(), dMax = ray.d.cwiseAbs().maxCoeff();
    std::vector<Segment> stack;
    stack.push_back({t0, t1, f0, f1});
    bool found = false;
    while (!stack.empty()) {
        Segment s = stack.back();
        stack.pop_back();
        Real len = (s.b - s.a) * dn;
        // The segment's box, widened by the rounding of the points on it
        Vec3 pa = ray.at(s.a), pb = ray.at(s.b);
        AABB box(pa.cwiseMin(pb), pa.cwiseMax(pb));
        Real slack = gamma(4) * (oMax + std::max(std::fabs(s.a), std::fabs(s.b)) * dMax);
        box = box.inflated(slack);
        if (len < specializeBelow && &eval == &m_eval) {
            // Hand the whole segment to a program specialised to its box
            m_local.setProgram(specialize(m_program, box));
            ++m_stats.bounds;
            bool got = bisect(m_local, ray, s.a, s.fa, s.b, s.fb, 0, mode, all, hit);
            if (got && mode != Mode::All) return true;
            found |= got;
            continue;
        }
        ++m_stats.bounds;
        Interval I = eval.bound(box);
        if (I.lo > iso || I.hi < iso) continue;  // no surface in this segment
        // Any crossing will do: a strict sign change of f at the ends proves one inside (the bound
        // not excluding it), where bisecting would find it
        if (mode == Mode::Any && ((s.fa < 0 && s.fb > 0) || (s.fa > 0 && s.fb < 0))) {
            const Real mid = 0.5 * (s.a + s.b);
            if (mid > s.a && mid < s.b) {
                hit->t = mid;
                hit->entering = s.fb > s.fa;
                return true;
            }
        }
        if (len <= featureMin || s.b - s.a <= 4 * kMachineEpsilon * std::fabs(s.b)) {
            if (!crossesIn(s.fa, s.fb)) continue;  // a graze, or a feature below the resolution
            BlobHit h;
            h.entering = s.fb > s.fa;
            if (s.fb == 0) {
                h.t = s.b;
                h.p = ray.at(s.b);
            } else if (mode == Mode::Any) {
                h.t = 0.5 * (s.a + s.b);
            } else {
                refine(eval, ray, s.a, s.fa, s.b, s.fb, h);  // inside the box: eval is exact
            }
            if (mode == Mode::All) {
                all->push_back(h);
                found = true;
                continue;
            }
            *hit = h;
            return true;
        }
        Real mid = 0.5 * (s.a + s.b);
        Real fm = field(eval, ray, mid);
        stack.push_back({mid, s.b, fm, s.fb});
        stack.push_back({s.a, mid, s.fa, fm});
    }
    return found;
}

bool BlobIntersector::traceSphere(const Ray& ray, Real t0, Real t1, BlobHit* hit) {
    const Real L = m_program.lipschitz();
    if (!std::isfinite(L) || !(L > 0)) return false;
    const Real dn = ray.d.norm();
    const Real eps = m_options.tolerance * m_scale;
    Real t = t0;
    for (int it = 0; it < 100000 && t <= t1; ++it) {
        Real f = field(ray, t);
        if (f >= 0) {
            hit->t = t;
            hit->p = ray.at(t);
            hit->entering = true;
            return true;
        }
        Real step = -f / L;  // distance that cannot reach the surface
        if (step < eps) {
            hit->t = t + step / dn;
            hit->p = ray.at(hit->t);
            hit->entering = true;
            return hit->t <= t1;
        }
        t += step / dn;
    }
    return false;
}

bool BlobIntersector::traceFixed(const Ray& ray, Real t0, Real t1, BlobHit* hit) {
    const Real dt = m_options.fixedStep * m_scale / ray.d.norm();
    Real a = t0, fa = field(ray, a);
    while (a < t1) {
        Real b = std::min(a + dt, t1), fb = field(ray, b);
        if ((fa < 0) != (fb < 0) || fb == 0) {
            refine(ray, a, fa, b, fb, *hit);
            return true;
        }
        a = b;
        fa = fb;
    }
    return false;
}

void BlobIntersector::refine(Evaluator& eval, const Ray& ray, Real lo, Real flo, Real hi, Real fhi,
                             BlobHit& hit) {
    // Newton steps on t from the analytic directional derivative, to tolerance * scale along
    // the ray
    hit.entering = fhi > flo;
    const Real tol = m_options.tolerance * m_scale / ray.d.norm();
    const Real iso = m_program.params().iso;
    auto g = [&](Real t, Real& v, Real& dv) {
        Vec3 grad;
        ++m_stats.evaluations;
        v = eval.valueAndGradient(ray.at(t), grad) - iso;
        dv = grad.dot(ray.d);
    };
    hit.t = refineRoot(lo, hi, flo, fhi, g, tol);
    hit.p = ray.at(hit.t);
}

void BlobIntersector::finish(const Ray& ray, BlobHit& hit) {
    Vec3 g;
    Real f;
    if (m_options.analyticNormals) {
        ++m_stats.evaluations;
        f = m_eval.valueAndGradient(hit.p, g);
    } else {
        g = m_eval.centralGradient(hit.p, &f);  // f(p) with the six points
        m_stats.evaluations += 7;
    }
    f -= m_program.params().iso;
    Real gn = g.norm();
    hit.n = gn > 0 ? Vec3(-g / gn) : Vec3(-ray.d.normalized());
    // Distance to the surface: first-order |f| / |grad f|, plus the rounding of p itself
    Real pRound = gamma(3) * (ray.o.cwiseAbs().maxCoeff() + std::fabs(hit.t) * ray.d.cwiseAbs().maxCoeff());
    Real dist = gn > 0 ? std::fabs(f) / gn : m_options.tolerance * m_scale;
    hit.error = dist + pRound + m_options.tolerance * m_scale;
}

Vec3 BlobIntersector::offsetOrigin(const BlobHit& hit, const Vec3& direction) {
    Real off = 2 * hit.error;
    Vec3 offset = off * hit.n;
    if (direction.dot(hit.n) < 0) offset = -offset;
    Vec3 p = hit.p + offset;
    // Round away from the surface so the offset survives the addition
    for (int i = 0; i < 3; ++i) {
        if (offset[i] > 0) p[i] = nextUp(p[i]);
        else if (offset[i] < 0) p[i] = nextDown(p[i]);
    }
    return p;
}

}  // namespace blobtree
