#include <blobtree/raymarch/polynomial.h>
#include <blobtree/raymarch/polynomial_surface.h>

#include <algorithm>
#include <cmath>

namespace blobtree {

namespace {

/// Expansion of (a + s b)^e for e = 0..maxE: row e holds C(e, m) a^(e-m) b^m, m = 0..e.
std::vector<std::vector<Real>> powerExpansions(Real a, Real b, int maxE) {
    std::vector<std::vector<Real>> rows(maxE + 1);
    rows[0] = {1};
    for (int e = 1; e <= maxE; ++e) {
        // Multiply the previous row by (a + s b): Pascal's rule with the powers built in
        rows[e].assign(e + 1, 0);
        for (int m = 0; m < e; ++m) {
            rows[e][m] += a * rows[e - 1][m];
            rows[e][m + 1] += b * rows[e - 1][m];
        }
    }
    return rows;
}

/// Roots s of the ray polynomial in [sLo, sHi], ascending.
std::vector<Real> rootsInRange(const RayPolynomial& rp, Real sLo, Real sHi,
                               PolynomialRootMethod method) {
    std::vector<Real> out;
    int n = rp.degree();
    if (n < 1 || !(sLo <= sHi)) return out;
    std::vector<Real> r(n);
    int m = 0;
    if (method == PolynomialRootMethod::Sturm) {
        m = realRootsSturm(rp.c.data(), n, nextDown(sLo), sHi, r.data());
    } else {
        m = realRootsLaguerre(rp.c.data(), n, r.data());
    }
    for (int i = 0; i < m; ++i)
        if (r[i] >= sLo && r[i] <= sHi) out.push_back(r[i]);
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace

RayPolynomial rayPolynomial(const Ray& ray, const std::vector<PolynomialTerm>& terms) {
    RayPolynomial rp;
    Real len = ray.d.norm();
    if (!(len > 0) || !std::isfinite(len)) return rp;
    // Move the origin to the closest point to the coordinate origin; unit direction
    Vec3 d = ray.d / len;
    Real sc = -ray.o.dot(d);
    rp.o = ray.o + sc * d;
    rp.d = d;
    rp.tShift = sc / len;
    rp.tScale = 1 / len;
    // Degree and per-axis exponents
    int deg = 0, mi = 0, mj = 0, mk = 0;
    for (const PolynomialTerm& term : terms) {
        if (term.c == 0 || term.i < 0 || term.j < 0 || term.k < 0) continue;
        deg = std::max(deg, term.i + term.j + term.k);
        mi = std::max(mi, term.i);
        mj = std::max(mj, term.j);
        mk = std::max(mk, term.k);
    }
    std::vector<std::vector<Real>> ex = powerExpansions(rp.o.x(), d.x(), mi);
    std::vector<std::vector<Real>> ey = powerExpansions(rp.o.y(), d.y(), mj);
    std::vector<std::vector<Real>> ez = powerExpansions(rp.o.z(), d.z(), mk);
    // Accumulate c x^i y^j z^k with the magnitudes of the summed products
    rp.c.assign(deg + 1, 0);
    std::vector<Real> mag(deg + 1, 0);
    for (const PolynomialTerm& term : terms) {
        if (term.c == 0 || term.i < 0 || term.j < 0 || term.k < 0) continue;
        for (int a = 0; a <= term.i; ++a) {
            Real va = term.c * ex[term.i][a];
            for (int b = 0; b <= term.j; ++b) {
                Real vab = va * ey[term.j][b];
                for (int g = 0; g <= term.k; ++g) {
                    Real v = vab * ez[term.k][g];
                    rp.c[a + b + g] += v;
                    mag[a + b + g] += std::fabs(v);
                }
            }
        }
    }
    // Leading coefficients that are rounding noise (the exact value is 0 when the direction
    // lies in the zero set of the top-degree form) would create spurious roots near infinity
    Real tol = gamma(4 * deg + 8);
    while (rp.c.size() > 1 && std::fabs(rp.c.back()) <= tol * mag[rp.c.size() - 1]) rp.c.pop_back();
    return rp;
}

std::vector<Real> polynomialCrossings(const Ray& ray, const std::vector<PolynomialTerm>& terms,
                                      Real tMin, Real tMax, PolynomialRootMethod method) {
    RayPolynomial rp = rayPolynomial(ray, terms);
    std::vector<Real> out;
    if (rp.c.empty()) return out;
    Real sLo = (tMin - rp.tShift) / rp.tScale, sHi = (tMax - rp.tShift) / rp.tScale;
    for (Real s : rootsInRange(rp, sLo, sHi, method)) {
        Real t = rp.tShift + s * rp.tScale;
        if (t >= tMin && t <= tMax) out.push_back(t);
    }
    return out;
}

bool intersectPolynomialSurface(const Ray& ray, const std::vector<PolynomialTerm>& terms, Real tMin,
                                Real tMax, ShapeHit& hit, PolynomialRootMethod method) {
    RayPolynomial rp = rayPolynomial(ray, terms);
    if (rp.c.empty()) return false;
    Real sLo = (tMin - rp.tShift) / rp.tScale, sHi = (tMax - rp.tShift) / rp.tScale;
    for (Real s : rootsInRange(rp, sLo, sHi, method)) {
        Real t = rp.tShift + s * rp.tScale;
        if (!(t > tMin && t < tMax)) continue;
        hit.t = t;
        hit.p = rp.o + s * rp.d;
        // Rounding of the shifted origin, and the root's first-order error along d
        int n = rp.degree();
        HornerValue hv = evaluatePolynomialWithBound(rp.c.data(), n, s);
        Real q = 0, dq = 0;
        evaluatePolynomialAndDerivative(rp.c.data(), n, s, q, dq);
        Real ds = dq != 0 ? (hv.errorBound + gamma(4 * n + 8) * std::fabs(q)) / std::fabs(dq) : 0;
        hit.pError = gamma(4) * (ray.o.cwiseAbs() + (std::fabs(rp.tShift) * ray.d).cwiseAbs()) +
                     gamma(3) * hit.p.cwiseAbs() + (ds + gamma(2) * std::fabs(s)) * rp.d.cwiseAbs();
        return true;
    }
    return false;
}

void polynomialIntervals(const Ray& ray, const std::vector<PolynomialTerm>& terms, Real tMin,
                         Real tMax, RayIntervals& out, PolynomialRootMethod method) {
    RayPolynomial rp = rayPolynomial(ray, terms);
    if (rp.c.empty()) return;
    Real sLo = (tMin - rp.tShift) / rp.tScale, sHi = (tMax - rp.tShift) / rp.tScale;
    std::vector<Real> s = rootsInRange(rp, sLo, sHi, method);
    int n = rp.degree();
    auto inside = [&](Real x) { return evaluatePolynomial(rp.c.data(), n, x) < 0; };
    auto toT = [&](Real x) {
        Real t = rp.tShift + x * rp.tScale;
        return std::min(std::max(t, tMin), tMax);
    };
    appendIntervalsFromCrossings(s.data(), static_cast<int>(s.size()), sLo, sHi, inside, toT, out);
}

}  // namespace blobtree
