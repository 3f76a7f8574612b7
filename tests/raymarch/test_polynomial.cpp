// Univariate root finders (reliability.md S4) on polynomials built from prescribed roots:
// spread over 1e-8..1e8, clustered within 1e-6 relative, double roots, and complex pairs
// near the real axis. Coefficients are multiplied out in long double and rounded to double.
//
// Separation criterion: a real root r is "separated" if its relative condition number in the
// (rounded) coefficients, kappa(r) = sum |c_i| |r|^i / (|r| |p'(r)|) (long double), is at most
// 1e4. The rounding of the coefficients then moves it by at most about (n + 1) u kappa
// < 2e-11 relative, and the solvers must find it within 1e-10 relative. A complex pair
// x +- iy is "distinguishable" from a real double root if |p(x)| (long double, on the double
// coefficients) exceeds 16 times the double Horner error bound at x; such a pair must never
// be reported as real.

#include <blobtree/raymarch/polynomial.h>

#include <catch2/catch.hpp>

#include "reference.h"

using namespace blobtree;
using namespace blobtree::test;
using LD = long double;

namespace {

struct Prescribed {
    std::vector<double> coeffs;      ///< rounded to double, lowest first
    std::vector<LD> realRoots;       ///< with multiplicity
    std::vector<LD> pairRe, pairIm;  ///< complex pairs x +- iy
    std::vector<LD> doubleRoots;     ///< exact double roots (also listed twice in realRoots)
    std::vector<std::vector<LD>> clusters;
};

LD magnitude(Rng& g) { return (g.chance(0.5) ? 1 : -1) * std::pow(10.0L, (LD)g.uniform(-8, 8)); }

Prescribed build(Rng& g, int family) {
    Prescribed p;
    int n = g.integer(2, 10);
    std::vector<LD> c{1};
    auto mulLinear = [&](LD r) {
        std::vector<LD> out(c.size() + 1, 0);
        for (std::size_t i = 0; i < c.size(); ++i) {
            out[i + 1] += c[i];
            out[i] -= r * c[i];
        }
        c = out;
    };
    auto mulQuadratic = [&](LD x, LD y) {
        // x^2 - 2 Re x + |z|^2
        std::vector<LD> out(c.size() + 2, 0);
        LD b = -2 * x, q = x * x + y * y;
        for (std::size_t i = 0; i < c.size(); ++i) {
            out[i + 2] += c[i];
            out[i + 1] += b * c[i];
            out[i] += q * c[i];
        }
        c = out;
    };
    int deg = 0;
    if (family == 1 && n >= 2) {
        // A cluster of 2 or 3 roots within 1e-6 relative
        int k = std::min(n, g.integer(2, 3));
        LD base = magnitude(g);
        std::vector<LD> cl;
        for (int i = 0; i < k; ++i) {
            LD r = base * (1 + (LD)g.uniform(-1e-6, 1e-6));
            cl.push_back(r);
            p.realRoots.push_back(r);
            mulLinear(r);
        }
        p.clusters.push_back(cl);
        deg += k;
    } else if (family == 2 && n >= 2) {
        // One or two exact double roots
        int k = (n >= 4 && g.chance(0.5)) ? 2 : 1;
        for (int i = 0; i < k; ++i) {
            LD r = (LD)(double)magnitude(g);
            p.doubleRoots.push_back(r);
            p.realRoots.push_back(r);
            p.realRoots.push_back(r);
            mulLinear(r);
            mulLinear(r);
            deg += 2;
        }
    } else if (family == 3 && n >= 2) {
        // One or two complex pairs near the real axis: y / |x| in [1e-6, 1e-3]
        int k = (n >= 4 && g.chance(0.5)) ? 2 : 1;
        for (int i = 0; i < k; ++i) {
            LD x = magnitude(g);
            LD y = std::fabs(x) * std::pow(10.0L, (LD)g.uniform(-6, -3));
            p.pairRe.push_back(x);
            p.pairIm.push_back(y);
            mulQuadratic(x, y);
            deg += 2;
        }
    }
    // The rest: real roots (70%) and well separated complex pairs
    while (deg < n) {
        if (n - deg >= 2 && g.chance(0.3)) {
            LD x = magnitude(g);
            LD y = std::fabs(x) * (LD)g.uniform(0.1, 2);
            p.pairRe.push_back(x);
            p.pairIm.push_back(y);
            mulQuadratic(x, y);
            deg += 2;
        } else {
            LD r = magnitude(g);
            p.realRoots.push_back(r);
            mulLinear(r);
            deg += 1;
        }
    }
    LD lead = std::pow(10.0L, (LD)g.uniform(-3, 3)) * (g.chance(0.5) ? 1 : -1);
    for (LD& x : c) p.coeffs.push_back((double)(lead * x));
    std::sort(p.realRoots.begin(), p.realRoots.end());
    return p;
}

LD evalLD(const std::vector<double>& c, LD x, LD* dp = nullptr, LD* mag = nullptr) {
    LD y = 0, d = 0, m = 0;
    for (int i = static_cast<int>(c.size()) - 1; i >= 0; --i) {
        d = d * x + y;
        y = y * x + c[i];
        m = m * std::fabs(x) + std::fabs((LD)c[i]);
    }
    if (dp) *dp = d;
    if (mag) *mag = m;
    return y;
}

/// Relative condition number of root r of the double polynomial.
LD kappa(const std::vector<double>& c, LD r) {
    LD dp = 0, mag = 0;
    evalLD(c, r, &dp, &mag);
    return mag / (std::fabs(r) * std::fabs(dp));
}

struct SolverStats {
    long polys = 0, separatedRoots = 0, separatedFound = 0, countChecks = 0, countOk = 0;
    long residualChecks = 0, residualOk = 0;
    long pairs = 0, distinguishablePairs = 0, pairsReported = 0, nrWouldReport = 0;
    long doubleRoots = 0, doubleFound2 = 0, doubleFound1 = 0, doubleFound0 = 0;
    long clusters = 0, clusterCountOk = 0;
    double maxRelErr = 0, maxResidual = 0;
    std::string firstFailure;
};

void checkSolver(const char* name, int family, int n, int (*solve)(const double*, int, double*)) {
    SolverStats st;
    for (int trial = 0; trial < n; ++trial) {
        Rng g(41 + family, trial);
        Prescribed p = build(g, family);
        int deg = static_cast<int>(p.coeffs.size()) - 1;
        std::vector<double> roots(deg);
        int m = solve(p.coeffs.data(), deg, roots.data());
        ++st.polys;
        std::ostringstream desc;
        desc.precision(20);
        desc << name << " family " << family << " trial " << trial << " coeffs";
        for (double x : p.coeffs) desc << " " << x;
        bool allSeparated = true;
        // Separated real roots: found within 1e-10, exactly once within 1e-6
        std::vector<LD> distinct = p.realRoots;
        distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
        for (LD r : distinct) {
            bool isDouble = std::count(p.realRoots.begin(), p.realRoots.end(), r) > 1;
            bool inCluster = false;
            for (const auto& cl : p.clusters)
                if (std::find(cl.begin(), cl.end(), r) != cl.end()) inCluster = true;
            if (isDouble || inCluster || !(kappa(p.coeffs, r) <= 1e4)) {
                allSeparated = false;
                continue;
            }
            ++st.separatedRoots;
            double best = kInfinity;
            int near = 0;
            double bestX = 0;
            for (int i = 0; i < m; ++i) {
                double rel = (double)(std::fabs(roots[i] - r) / std::fabs(r));
                if (rel < best) {
                    best = rel;
                    bestX = roots[i];
                }
                if (rel < 1e-6) ++near;
            }
            st.maxRelErr = std::max(st.maxRelErr, best);
            if (best <= 1e-10 && near == 1) {
                ++st.separatedFound;
                // Polished residual within a small multiple of the Horner bound
                HornerValue hv = evaluatePolynomialWithBound(p.coeffs.data(), deg, bestX);
                ++st.residualChecks;
                double ratio = hv.errorBound > 0 ? std::fabs(hv.value) / hv.errorBound : 0;
                st.maxResidual = std::max(st.maxResidual, ratio);
                if (ratio <= 4) ++st.residualOk;
            } else if (st.firstFailure.empty()) {
                std::ostringstream f;
                f.precision(20);
                f << desc.str() << " root " << (double)r << " best rel " << best << " near "
                  << near;
                st.firstFailure = f.str();
            }
        }
        // Reported roots that match no prescribed real root (within 1e-6 relative)
        std::vector<double> spurious;
        for (int i = 0; i < m; ++i) {
            bool matched = false;
            for (LD r : p.realRoots)
                if (std::fabs(roots[i] - r) <= 1e-6 * std::fabs(r)) matched = true;
            if (!matched) spurious.push_back(roots[i]);
        }
        // Near-real complex pairs (y <= 1e-3 |x|) that are distinguishable: never real
        for (std::size_t k = 0; k < p.pairRe.size(); ++k) {
            LD x = p.pairRe[k], y = p.pairIm[k];
            if (y > 1e-3 * std::fabs(x)) continue;
            ++st.pairs;
            if (y <= 4e-6 * std::fabs(x)) ++st.nrWouldReport;
            HornerValue hv = evaluatePolynomialWithBound(p.coeffs.data(), deg, (double)x);
            LD px = evalLD(p.coeffs, (double)x);
            if (!(std::fabs(px) > 16 * hv.errorBound)) {
                allSeparated = false;
                continue;
            }
            ++st.distinguishablePairs;
            for (double xs : spurious)
                if (std::fabs(xs - x) <= 10 * y) {
                    ++st.pairsReported;
                    if (st.firstFailure.empty())
                        st.firstFailure = desc.str() + " reported a near-real complex pair";
                    break;
                }
        }
        // Double roots: how many roots are reported within 1e-6 relative
        for (LD r : p.doubleRoots) {
            ++st.doubleRoots;
            int near = 0;
            for (int i = 0; i < m; ++i)
                if (std::fabs(roots[i] - r) <= 1e-6 * std::fabs(r)) ++near;
            (near >= 2 ? st.doubleFound2 : (near == 1 ? st.doubleFound1 : st.doubleFound0))++;
        }
        // Clusters: the number of roots reported within 1e-5 relative of the cluster
        for (const auto& cl : p.clusters) {
            ++st.clusters;
            int near = 0;
            for (int i = 0; i < m; ++i)
                if (std::fabs(roots[i] - cl[0]) <= 1e-5 * std::fabs(cl[0])) ++near;
            if (near == static_cast<int>(cl.size())) ++st.clusterCountOk;
        }
        // Exact count when every root is separated or distinguishable
        if (allSeparated && p.doubleRoots.empty() && p.clusters.empty()) {
            ++st.countChecks;
            if (m == static_cast<int>(p.realRoots.size()))
                ++st.countOk;
            else if (st.firstFailure.empty())
                st.firstFailure = desc.str() + " wrong count " + std::to_string(m);
        }
    }
    std::printf(
        "[raymarch] %-8s family %d: polys %ld  separated %ld/%ld (max rel err %.2g)  count "
        "%ld/%ld  residual<=4 bound %ld/%ld (max %.2g)  near-real pairs reported %ld of %ld "
        "distinguishable (NR's |Im|<=4e-6|Re| test: %ld of %ld)  double roots 2/1/0 found: "
        "%ld/%ld/%ld  clusters with right count %ld/%ld\n",
        name, family, st.polys, st.separatedFound, st.separatedRoots, st.maxRelErr, st.countOk,
        st.countChecks, st.residualOk, st.residualChecks, st.maxResidual, st.pairsReported,
        st.distinguishablePairs, st.nrWouldReport, st.pairs, st.doubleFound2, st.doubleFound1,
        st.doubleFound0, st.clusterCountOk, st.clusters);
    INFO(st.firstFailure);
    CHECK(st.separatedFound == st.separatedRoots);
    CHECK(st.countOk == st.countChecks);
    CHECK(st.residualOk == st.residualChecks);
    CHECK(st.pairsReported == 0);
    CHECK(st.separatedRoots > n / 2);
}

int laguerreSolve(const double* c, int n, double* r) { return realRootsLaguerre(c, n, r); }
int sturmSolve(const double* c, int n, double* r) {
    return realRootsSturm(c, n, -kInfinity, kInfinity, r);
}

}  // namespace

TEST_CASE("Laguerre: prescribed roots", "[raymarch][polynomial][laguerre]") {
    for (int family = 0; family < 4; ++family)
        checkSolver("Laguerre", family, 10000, laguerreSolve);
}

TEST_CASE("Sturm: prescribed roots", "[raymarch][polynomial][sturm]") {
    for (int family = 0; family < 4; ++family) checkSolver("Sturm", family, 10000, sturmSolve);
}
