// Superellipsoid, supertoroid and ratioquadric tests against an independent reference: the
// chord inside the box is split at the symmetry planes (where F is not smooth), each piece is
// sampled densely (48 samples, in double), sign changes are refined by bisection and every
// sampled local extremum by golden-section search in long double (powl), which also finds
// roots between two samples of the same sign. The grazing margin is |F| / |grad F| (long
// double) at the extrema and at the origin.
//
// 2e4 rays per shape (the long double reference costs about 0.1 ms a ray).

#include <blobtree/fields/aabb.h>
#include <blobtree/raymarch/superquadric.h>

#include <catch2/catch.hpp>
#include <functional>

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;
using LD = long double;

namespace {

struct LVec {
    LD x, y, z;
};

/// A shape for the reference: F and grad F in long double, F in double, box, planes.
struct RefShape {
    std::function<LD(const LVec&)> F;
    std::function<LVec(const LVec&)> grad;
    std::function<double(const Vec3&)> Fd;
    AABB box;
    std::vector<Vec3> planes;
};

LD sgnl(LD x) { return x < 0 ? -1 : 1; }

RefShape superellipsoidRef(double e1, double e2) {
    RefShape s;
    LD a1 = 2 / (LD)e1, a2 = 2 / (LD)e2, beta = (LD)e2 / (LD)e1;
    s.F = [=](const LVec& p) {
        return powl(powl(fabsl(p.x), a2) + powl(fabsl(p.y), a2), beta) + powl(fabsl(p.z), a1) - 1;
    };
    s.grad = [=](const LVec& p) {
        LD u = powl(fabsl(p.x), a2) + powl(fabsl(p.y), a2);
        LD h = beta * powl(u, beta - 1) * a2;
        return LVec{h * powl(fabsl(p.x), a2 - 1) * sgnl(p.x),
                    h * powl(fabsl(p.y), a2 - 1) * sgnl(p.y),
                    a1 * powl(fabsl(p.z), a1 - 1) * sgnl(p.z)};
    };
    double da1 = 2 / e1, da2 = 2 / e2, db = e2 / e1;
    s.Fd = [=](const Vec3& p) {
        return std::pow(std::pow(std::fabs(p.x()), da2) + std::pow(std::fabs(p.y()), da2), db) +
               std::pow(std::fabs(p.z()), da1) - 1;
    };
    s.box = AABB(Vec3::Constant(-1), Vec3::Constant(1));
    s.planes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 0), Vec3(1, -1, 0)};
    return s;
}

RefShape supertoroidRef(double R, double r, double e1, double e2) {
    RefShape s;
    LD a1 = 2 / (LD)e1, a2 = 2 / (LD)e2, LR = R, Lr = r;
    s.F = [=](const LVec& p) {
        LD sr = powl(powl(fabsl(p.x), a2) + powl(fabsl(p.y), a2), 1 / a2);
        return powl(fabsl(sr - LR) / Lr, a1) + powl(fabsl(p.z) / Lr, a1) - 1;
    };
    s.grad = [=](const LVec& p) {
        LD u = powl(fabsl(p.x), a2) + powl(fabsl(p.y), a2);
        LD sr = powl(u, 1 / a2);
        LD dq = a1 / Lr * powl(fabsl(sr - LR) / Lr, a1 - 1) * sgnl(sr - LR);
        LD ds = powl(u, 1 / a2 - 1);
        return LVec{dq * ds * powl(fabsl(p.x), a2 - 1) * sgnl(p.x),
                    dq * ds * powl(fabsl(p.y), a2 - 1) * sgnl(p.y),
                    a1 / Lr * powl(fabsl(p.z) / Lr, a1 - 1) * sgnl(p.z)};
    };
    double da1 = 2 / e1, da2 = 2 / e2;
    s.Fd = [=](const Vec3& p) {
        double sr =
            std::pow(std::pow(std::fabs(p.x()), da2) + std::pow(std::fabs(p.y()), da2), 1 / da2);
        return std::pow(std::fabs(sr - R) / r, da1) + std::pow(std::fabs(p.z()) / r, da1) - 1;
    };
    s.box = AABB(Vec3(-(R + r), -(R + r), -r), Vec3(R + r, R + r, r));
    s.planes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 0), Vec3(1, -1, 0)};
    return s;
}

RefShape ratioquadricRef(const Vec3& e) {
    RefShape s;
    LD p0 = e.x(), p1 = e.y(), p2 = e.z();
    auto g = [](LD u, LD p) { return u / (p + (1 - p) * u); };
    auto dg = [](LD u, LD p) { return p / ((p + (1 - p) * u) * (p + (1 - p) * u)); };
    s.F = [=](const LVec& q) { return g(q.x * q.x, p0) + g(q.y * q.y, p1) + g(q.z * q.z, p2) - 1; };
    s.grad = [=](const LVec& q) {
        return LVec{dg(q.x * q.x, p0) * 2 * q.x, dg(q.y * q.y, p1) * 2 * q.y,
                    dg(q.z * q.z, p2) * 2 * q.z};
    };
    s.Fd = [=](const Vec3& q) { return (double)s.F(LVec{q.x(), q.y(), q.z()}); };
    s.box = AABB(Vec3::Constant(-1), Vec3::Constant(1));
    s.planes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    return s;
}

struct SqReference {
    std::vector<LD> roots;
    LD margin = 1e300;
};

/// Reference crossings with t in [tLo, inf) (long double), and the grazing margin.
SqReference sqReference(const Ray& ray, const RefShape& sh, double tLo) {
    SqReference ref;
    auto at = [&](LD t) {
        return LVec{(LD)ray.o.x() + t * (LD)ray.d.x(), (LD)ray.o.y() + t * (LD)ray.d.y(),
                    (LD)ray.o.z() + t * (LD)ray.d.z()};
    };
    auto F = [&](LD t) { return sh.F(at(t)); };
    auto dist = [&](LD t) {
        LVec p = at(t);
        LVec gr = sh.grad(p);
        LD gn = sqrtl(gr.x * gr.x + gr.y * gr.y + gr.z * gr.z);
        return gn > 0 ? fabsl(sh.F(p)) / gn : LD(0);
    };
    ref.margin = dist(0);
    if (!std::isfinite((double)ref.margin)) ref.margin = 0;
    // Chord of the box (slightly enlarged)
    LD lo = tLo, hi = 1e300L;
    for (int i = 0; i < 3; ++i) {
        LD o = ray.o[i], d = ray.d[i];
        LD bl = sh.box.lo[i] * (1 + 1e-9L), bh = sh.box.hi[i] * (1 + 1e-9L);
        if (d == 0) {
            if (o < bl || o > bh) return ref;
            continue;
        }
        LD a = (bl - o) / d, b = (bh - o) / d;
        if (a > b) std::swap(a, b);
        lo = std::max(lo, a);
        hi = std::min(hi, b);
    }
    if (!(lo < hi)) return ref;
    // Pieces between the symmetry planes
    std::vector<LD> cuts{lo, hi};
    for (const Vec3& n : sh.planes) {
        LD nd = (LD)n.x() * ray.d.x() + (LD)n.y() * ray.d.y() + (LD)n.z() * ray.d.z();
        LD no = (LD)n.x() * ray.o.x() + (LD)n.y() * ray.o.y() + (LD)n.z() * ray.o.z();
        if (nd != 0) {
            LD t = -no / nd;
            if (t > lo && t < hi) cuts.push_back(t);
        }
    }
    std::sort(cuts.begin(), cuts.end());
    auto bisect = [&](LD a, LD b, LD fa) {
        for (int it = 0; it < 80; ++it) {
            LD m = 0.5L * (a + b);
            if (!(m > a && m < b)) break;
            LD fm = F(m);
            if ((fm < 0) == (fa < 0)) {
                a = m;
                fa = fm;
            } else {
                b = m;
            }
        }
        return 0.5L * (a + b);
    };
    // Golden-section search (in double) for an extremum: sign +1 a minimum, -1 a maximum
    auto Fd = [&](double t) { return sh.Fd(ray.o + t * ray.d); };
    auto golden = [&](double a, double b, double sign) {
        const double g = 0.6180339887498949;
        double x1 = b - g * (b - a), x2 = a + g * (b - a);
        double f1 = sign * Fd(x1), f2 = sign * Fd(x2);
        for (int it = 0; it < 45; ++it) {
            if (f1 < f2) {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - g * (b - a);
                f1 = sign * Fd(x1);
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + g * (b - a);
                f2 = sign * Fd(x2);
            }
        }
        // The best of the bracket and its ends (the extremum may sit at a piece end)
        double best = 0.5 * (a + b);
        return best;
    };
    const int n = 48;
    std::vector<LD> ts(n + 1);
    std::vector<double> fs(n + 1);
    for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
        LD a = cuts[k], b = cuts[k + 1];
        if (!(b > a)) continue;
        for (int i = 0; i <= n; ++i) {
            ts[i] = a + (b - a) * i / n;
            fs[i] = Fd((double)ts[i]);
        }
        for (int i = 0; i < n; ++i)
            if ((fs[i] < 0) != (fs[i + 1] < 0))
                ref.roots.push_back(bisect(ts[i], ts[i + 1], F(ts[i])));
        // Sampled extrema, the piece ends included (F may have a kink on a plane)
        for (int j = 0; j <= n; ++j) {
            for (int sgn = -1; sgn <= 1; sgn += 2) {
                double fj = sgn * fs[j];
                double fl = j > 0 ? sgn * fs[j - 1] : kInfinity;
                double fr = j < n ? sgn * fs[j + 1] : kInfinity;
                if (!(fj <= fl && fj <= fr)) continue;
                int jl = std::max(0, j - 1), jr = std::min(n, j + 1);
                double te = golden((double)ts[jl], (double)ts[jr], sgn);
                // Compare with the bracket ends: keep the most extreme point
                double candidates[3] = {te, (double)ts[jl], (double)ts[jr]};
                double tBest = te, fBest = sgn * Fd(te);
                for (double tc : candidates)
                    if (sgn * Fd(tc) < fBest) {
                        fBest = sgn * Fd(tc);
                        tBest = tc;
                    }
                ref.margin = std::min(ref.margin, dist(tBest));
                LD fe = F(tBest);
                // A pair of roots between samples of the same sign
                if ((fe < 0) != (fs[j] < 0) && (fs[jl] < 0) == (fs[j] < 0) &&
                    (fs[jr] < 0) == (fs[j] < 0)) {
                    if (tBest > (double)ts[jl])
                        ref.roots.push_back(bisect(ts[jl], tBest, F(ts[jl])));
                    if (tBest < (double)ts[jr]) ref.roots.push_back(bisect(tBest, ts[jr], fe));
                }
            }
        }
    }
    std::sort(ref.roots.begin(), ref.roots.end());
    ref.roots.erase(
        std::unique(ref.roots.begin(), ref.roots.end(),
                    [](LD x, LD y) { return fabsl(x - y) <= 1e-15L * (fabsl(x) + 1e-300L); }),
        ref.roots.end());
    return ref;
}

template <typename Make, typename Test>
ShapeStats runSq(const char* name, int seed, int nRays, Make&& make, Test&& test) {
    ShapeStats st;
    st.name = name;
    for (int trial = 0; trial < nRays; ++trial) {
        Rng g(seed, trial);
        double scale = 1;
        std::vector<double> params;
        RefShape sh = make(g, scale, params);
        // An inside point by rejection in the box
        Vec3 pIn = Vec3::Zero();
        bool haveInside = false;
        for (int k = 0; k < 30 && !haveInside; ++k) {
            Vec3 c = g.inBox(sh.box.lo, sh.box.hi);
            if (sh.Fd(c) < -1e-3) {
                pIn = c;
                haveInside = true;
            }
        }
        bool inside = haveInside && g.chance(0.2);
        Ray ray = makeTestRay(g, Vec3::Zero(), scale, sh.box.hi / scale, inside, pIn);
        SqReference ref = sqReference(ray, sh, 0);
        if (!inside && !ref.roots.empty() && g.chance(0.3)) {
            // Adversarial: tangent at the reference hit, offset along the normal
            LD t = ref.roots[0];
            Vec3 p = ray.o + (double)t * ray.d;
            LVec gr = sh.grad(LVec{p.x(), p.y(), p.z()});
            Vec3 n = Vec3((double)gr.x, (double)gr.y, (double)gr.z).normalized();
            if (n.allFinite()) {
                Vec3 tangent = n.cross(g.unitVector()).normalized();
                p += (g.chance(0.5) ? 1 : -1) * std::pow(10.0, g.uniform(-15, -2)) * scale * n;
                ray.o = p - scale * std::pow(10.0, g.uniform(0.01, 6)) * tangent;
                ray.d = tangent * (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-3, 3)));
                ref = sqReference(ray, sh, 0);
            }
        }
        ShapeHit hit;
        bool got = test(ray, params, hit);
        ++st.rays;
        double on = ray.o.norm();
        if (got && !(std::isfinite(hit.t) && hit.p.allFinite())) ++st.nonFinite;
        if ((double)ref.margin < grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        bool refHit = false;
        LD tRef = 0;
        for (LD t : ref.roots)
            if (t > 0) {
                refHit = true;
                tRef = t;
                break;
            }
        st.refHits += refHit;
        std::ostringstream desc;
        desc.precision(17);
        desc << "trial " << trial << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
             << " params";
        for (double x : params) desc << " " << x;
        desc << " tRef=" << (double)tRef << " t=" << (got ? hit.t : -1.0)
             << " margin/u(|o|+s)=" << (double)ref.margin / (kU * (on + scale));
        if (got != refHit) {
            (got ? st.falseHits : st.missed)++;
            st.fail(desc.str());
            continue;
        }
        if (!got) continue;
        LVec p{(LD)ray.o.x() + tRef * (LD)ray.d.x(), (LD)ray.o.y() + tRef * (LD)ray.d.y(),
               (LD)ray.o.z() + tRef * (LD)ray.d.z()};
        LVec gr = sh.grad(p);
        LD gn = sqrtl(gr.x * gr.x + gr.y * gr.y + gr.z * gr.z);
        LD dLen = ray.d.norm();
        LD cosT = fabsl(gr.x * ray.d.x() + gr.y * ray.d.y() + gr.z * ray.d.z()) / (gn * dLen);
        LD tErr = fabsl((LD)hit.t - tRef) * dLen * cosT / (kU * (on + scale));
        st.maxTError = std::max(st.maxTError, (double)tErr);
        LVec ph{hit.p.x(), hit.p.y(), hit.p.z()};
        LVec gh = sh.grad(ph);
        LD dist =
            fabsl(sh.F(ph)) / sqrtl(gh.x * gh.x + gh.y * gh.y + gh.z * gh.z) / (kU * (on + scale));
        st.maxDistError = std::max(st.maxDistError, (double)dist);
        if ((double)tErr > 256 || (double)dist > 256) st.fail("accuracy: " + desc.str());
    }
    return st;
}

void report(ShapeStats& st, int n) {
    st.print();
    INFO(st.name << ": " << st.firstFailure);
    CHECK(st.missed == 0);
    CHECK(st.falseHits == 0);
    CHECK(st.nonFinite == 0);
    CHECK(st.maxTError <= 256);
    CHECK(st.maxDistError <= 256);
    CHECK(st.refHits > n / 10);
}

}  // namespace

TEST_CASE("Superellipsoid against a sampled long double reference", "[raymarch][superquadric]") {
    const int n = 20000;
    ShapeStats st = runSq(
        "superellipsoid", 71, n,
        [](Rng& g, double& scale, std::vector<double>& params) {
            double e1 = g.logUniform(0.25, 2.5), e2 = g.logUniform(0.25, 2.5);
            params = {e1, e2};
            scale = 1;
            return superellipsoidRef(e1, e2);
        },
        [](const Ray& r, const std::vector<double>& p, ShapeHit& h) {
            return intersectSuperellipsoid(r, p[0], p[1], 0, kInfinity, h);
        });
    report(st, n);
}

TEST_CASE("Supertoroid against a sampled long double reference", "[raymarch][superquadric]") {
    const int n = 20000;
    ShapeStats st = runSq(
        "supertoroid", 72, n,
        [](Rng& g, double& scale, std::vector<double>& params) {
            double R = 1, r = g.uniform(0.1, 0.7), e1 = g.logUniform(0.3, 2.5),
                   e2 = g.logUniform(0.3, 2.5);
            params = {R, r, e1, e2};
            scale = R + r;
            return supertoroidRef(R, r, e1, e2);
        },
        [](const Ray& r, const std::vector<double>& p, ShapeHit& h) {
            return intersectSupertoroid(r, p[0], p[1], p[2], p[3], 0, kInfinity, h);
        });
    report(st, n);
}

TEST_CASE("Ratioquadric against a sampled long double reference", "[raymarch][superquadric]") {
    const int n = 20000;
    ShapeStats st = runSq(
        "ratioquadric", 73, n,
        [](Rng& g, double& scale, std::vector<double>& params) {
            Vec3 e(g.uniform(0.05, 1), g.uniform(0.05, 1), g.uniform(0.05, 1));
            params = {e.x(), e.y(), e.z()};
            scale = 1;
            return ratioquadricRef(e);
        },
        [](const Ray& r, const std::vector<double>& p, ShapeHit& h) {
            return intersectRatioquadric(r, Vec3(p[0], p[1], p[2]), 0, kInfinity, h);
        });
    report(st, n);
}
