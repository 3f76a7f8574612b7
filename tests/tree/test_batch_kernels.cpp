// The batch evaluator's inlined point kernels against Kernel::valueSq, to the last bit.

#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

using namespace blobtree;

TEST_CASE("batched cubic spline point sums equal Kernel::valueSq to the last bit",
          "[program][batch]") {
    // Eight point blobs (a group small enough to skip its BVH: the vectorised member-outer
    // loop), 6 apart so that at most one reaches any sample point, with radii powers of two
    // (1 / R^2 exact) and strengths of both signs
    const Real radii[8] = {1, 0.5, 2, 0.25, 1, 2, 0.5, 1};
    const Real strengths[8] = {1, -0.75, 2.5, 0.3, -1.25, 1, 0.6, 3};
    std::vector<Tree> blobs;
    std::vector<Vec3> centres;
    for (int m = 0; m < 8; ++m) {
        centres.push_back(Vec3(6 * m, 0.375 * m, -0.5 * m));
        blobs.push_back(point(centres[m], radii[m], strengths[m], KernelSpec::cubicSpline()));
    }
    Program p = compile(sum(blobs));
    Kernel k = Kernel::resolve(KernelSpec::cubicSpline(), 1, 1);

    // Around each centre: the centre, the junction a = 1/2 and the support end a = 1 along the
    // axes and the ulps beside them, and points on rays in several directions at distances
    // from 0 to 1.1 R (past the support)
    std::vector<Vec3> pts;
    std::vector<Real> expect;
    for (int m = 0; m < 8; ++m) {
        const Vec3& c = centres[m];
        const Real R = radii[m];
        auto add = [&](const Vec3& q) {
            pts.push_back(q);
            Real dx = q.x() - c.x(), dy = q.y() - c.y(), dz = q.z() - c.z();
            Real u = (dx * dx + dy * dy + dz * dz) * (1 / (R * R));
            expect.push_back(strengths[m] * k.valueSq(u));
        };
        add(c);
        for (Real a : {Real(0.5), Real(1)}) {
            Real d = a * R;
            for (Real dd : {nextDown(nextDown(d)), nextDown(d), d, nextUp(d), nextUp(nextUp(d))}) {
                add(c + Vec3(dd, 0, 0));
                add(c - Vec3(0, dd, 0));
                add(c + Vec3(0, 0, dd));
            }
        }
        const Vec3 dirs[4] = {Vec3(1, 2, 2) / 3, Vec3(-0.6, 0, 0.8), Vec3(0.48, -0.6, 0.64),
                              Vec3(0, -1, 0)};
        for (const Vec3& d : dirs)
            for (int i = 0; i <= 220; ++i) add(c + (R * i / 200) * d);
    }
    Evaluator e(p);
    std::vector<Real> batch(pts.size());
    e.values(pts.data(), pts.size(), batch.data());
    int differing = 0, inside = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        INFO("point " << i << " (" << pts[i].transpose() << ")");
        CHECK(batch[i] == expect[i]);
        differing += batch[i] != expect[i];
        inside += expect[i] != 0;
        // the point path agrees to rounding (it may compute the distance another way)
        CHECK(std::fabs(e.value(pts[i]) - expect[i]) <= 1e-14);
    }
    CHECK(differing == 0);
    CHECK(inside > int(pts.size()) * 3 / 4);  // most points are inside a support
}
