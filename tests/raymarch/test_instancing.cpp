// Instancing: a sphere placed by an affine map is an ellipsoid; the hit found in local space
// (ray transformed, direction not normalised, so t is shared) must equal the analytic hit of
// the ellipsoid F_w(p) = |A^-1 (p - b) - c|^2 - r^2 solved in __float128, and the normal
// mapped by the inverse transpose must point along grad F_w.

#include <blobtree/raymarch/instancing.h>
#include <blobtree/raymarch/sphere.h>

#include <catch2/catch.hpp>

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;

namespace {

/// 3x3 inverse in __float128 (cofactors).
void inverseQ(const Mat3& m, Q inv[3][3]) {
    Q a[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) a[i][j] = m(i, j);
    Q det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
            a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
            a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            int i1 = (j + 1) % 3, i2 = (j + 2) % 3, j1 = (i + 1) % 3, j2 = (i + 2) % 3;
            inv[i][j] = (a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]) / det;
        }
}

QVec mulQ3(Q m[3][3], const QVec& v) {
    return QVec(m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
                m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
                m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z);
}
QVec mulQ3T(Q m[3][3], const QVec& v) {
    return QVec(m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
                m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
                m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z);
}

}  // namespace

TEST_CASE("Instancing: transformed sphere equals the analytic ellipsoid",
          "[raymarch][instancing]") {
    const int n = 100000;
    ShapeStats st;
    st.name = "instanced sphere";
    double maxAngle = 0, maxAngleUnit = 0;
    for (int trial = 0; trial < n; ++trial) {
        Rng g(101, trial);
        // worldFromLocal = R1 S R2 + b, condition number up to 100
        Mat3 r1 =
            Eigen::AngleAxis<double>(g.uniform(0, 2 * kPi), g.unitVector()).toRotationMatrix();
        Mat3 r2 =
            Eigen::AngleAxis<double>(g.uniform(0, 2 * kPi), g.unitVector()).toRotationMatrix();
        Vec3 sc(g.logUniform(0.1, 10), g.logUniform(0.1, 10), g.logUniform(0.1, 10));
        Affine m;
        m.A = r1 * sc.asDiagonal() * r2;
        m.b = 10 * Vec3(g.uniform(-1, 1), g.uniform(-1, 1), g.uniform(-1, 1));
        Instance inst(m);
        Vec3 c(g.uniform(-1, 1), g.uniform(-1, 1), g.uniform(-1, 1));
        double r = g.uniform(0.5, 2);
        double scale = sc.maxCoeff() * (c.norm() + r) + m.b.norm();
        double kappa = sc.maxCoeff() / sc.minCoeff();
        double size = sc.maxCoeff() * r;
        Ray world = makeTestRay(g, m.apply(c), size, Vec3::Constant(1), false, Vec3::Zero());
        // Code: local sphere test, point back, normal by the inverse transpose
        Ray local = inst.rayToLocal(world);
        ShapeHit lh;
        bool got = intersectSphere(local, c, r, 0, kInfinity, lh);
        // Reference: the world quadratic |Ainv (o + t d - b) - c|^2 - r^2 in __float128
        Q ainv[3][3];
        inverseQ(m.A, ainv);
        QVec oq = mulQ3(ainv, QVec(world.o) - QVec(m.b)) - QVec(c), dq = mulQ3(ainv, QVec(world.d));
        Q a = dot(dq, dq), b = 2 * dot(oq, dq), cc = dot(oq, oq) - Q(r) * Q(r);
        Q disc = b * b - 4 * a * cc;
        // Grazing margin, measured in world distance: the local margin times the smallest scale
        Q tStar = -b / (2 * a);
        Q fl = qsqrt(qmax(0, dot(oq, oq) - b * b / (4 * a)));
        Q margin = qabs(norm(oq) - r);
        if (tStar > 0) margin = qmin(margin, qabs(fl - r));
        margin *= sc.minCoeff();
        ++st.rays;
        double on = world.o.norm();
        if (D(margin) < kappa * grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        bool refHit = false;
        Q tRef = 0;
        if (disc >= 0) {
            Q s = qsqrt(disc);
            Q q = b < 0 ? -(b - s) / 2 : -(b + s) / 2;
            Q t0 = q / a, t1 = cc / q;
            if (t0 > t1) std::swap(t0, t1);
            if (t0 > 0) {
                refHit = true;
                tRef = t0;
            } else if (t1 > 0) {
                refHit = true;
                tRef = t1;
            }
        }
        st.refHits += refHit;
        if (got != refHit) {
            (got ? st.falseHits : st.missed)++;
            std::ostringstream desc;
            desc << "trial " << trial;
            st.fail(desc.str());
            continue;
        }
        if (!got) continue;
        ShapeHit wh = inst.hitToWorld(lh);
        // t error in world distance, scaled by cos(theta) of the world surface
        QVec pRef = QVec(world.o) + tRef * QVec(world.d);
        QVec lp = mulQ3(ainv, pRef - QVec(m.b)) - QVec(c);
        QVec grad = mulQ3T(ainv, lp);  // grad F_w / 2
        Q dLen = norm(QVec(world.d));
        Q cosT = qabs(dot(grad, QVec(world.d))) / (norm(grad) * dLen);
        Q tErr = qabs(Q(wh.t) - tRef) * dLen * cosT / (kU * (on + scale) * kappa);
        st.maxTError = std::max(st.maxTError, D(tErr));
        // Hit point: the world point of the local hit is on the ellipsoid within its rounding
        QVec lpHit = mulQ3(ainv, QVec(wh.p) - QVec(m.b)) - QVec(c);
        Q dist = qabs(norm(lpHit) - r) * sc.minCoeff() / (kU * (on + scale) * kappa);
        st.maxDistError = std::max(st.maxDistError, D(dist));
        // Normal: inverse transpose of the local normal vs the analytic world gradient
        // 2 A^-T (A^-1 (p_w - b) - c) at the exact image p_w = A p_l + b of the local hit
        Vec3 nCode = inst.normalToWorld(lh.p - c);
        QVec gHit = mulQ3T(ainv, QVec(lh.p) - QVec(c));
        Vec3 nRef = gHit.toVec3().normalized();
        double angle = std::atan2(nCode.cross(nRef).norm(), nCode.dot(nRef));
        maxAngle = std::max(maxAngle, angle);
        maxAngleUnit = std::max(maxAngleUnit, angle / (kU * kappa * kappa));
        if (D(tErr) > 256 || D(dist) > 256) st.fail("accuracy, trial " + std::to_string(trial));
    }
    st.print();
    std::printf("[raymarch]   normal angle error max %.3g rad (%.3g u kappa^2)\n", maxAngle,
                maxAngleUnit);
    INFO(st.firstFailure);
    CHECK(st.missed == 0);
    CHECK(st.falseHits == 0);
    // Errors in units of u (|o| + scale) kappa(A): the map's rounding is amplified by kappa
    CHECK(st.maxTError <= 256);
    CHECK(st.maxDistError <= 256);
    // Normals: within 64 u kappa^2 (kappa <= 100: < 8e-11 rad)
    CHECK(maxAngleUnit <= 64);
    CHECK(st.refHits > n / 10);
}

TEST_CASE("Instancing: t is the same in both spaces", "[raymarch][instancing]") {
    Affine m = Affine::translation(Vec3(5, 0, 0)) * Affine::scaling(Vec3(2, 3, 4));
    Instance inst(m);
    Ray world(Vec3(5, 0, -10), Vec3(0, 0, 2));
    Ray local = inst.rayToLocal(world);
    CHECK(local.d.isApprox(Vec3(0, 0, 0.5)));
    ShapeHit lh;
    REQUIRE(intersectSphere(local, Vec3::Zero(), 1, 0, kInfinity, lh));
    // World ellipsoid with semi-axis 4 in z: hit at z = -4, t = 3
    CHECK(lh.t == Approx(3).epsilon(1e-15));
    ShapeHit wh = inst.hitToWorld(lh);
    CHECK(wh.p.isApprox(Vec3(5, 0, -4)));
    CHECK(inst.normalToWorld(lh.p).isApprox(Vec3(0, 0, -1)));
    // A sheared normal: the inverse transpose, not A itself
    Affine shear;
    shear.A << 1, 1, 0, 0, 1, 0, 0, 0, 1;
    Instance si(shear);
    Vec3 n = si.normalToWorld(Vec3(1, 0, 0));
    Vec3 tangentWorld = shear.applyLinear(Vec3(0, 1, 0));  // a local tangent of the plane x = 0
    CHECK(std::fabs(n.dot(tangentWorld)) < 1e-15);
    CHECK(n.norm() == Approx(1).epsilon(1e-15));
}
