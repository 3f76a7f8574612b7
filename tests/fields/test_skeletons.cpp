// Tests of the skeleton distances against brute force over dense samples of each skeleton.
// A sample set S of a skeleton X with covering radius c (every point of X is within c of a
// sample) brackets the true distance: d_S - c <= d <= d_S. The checks are
//   d <= d_S + tiny        (a true distance never exceeds a sampled one)
//   d_S - d <= c + tiny    (the sampling is dense)
// with tiny = 1e-12 covering the double rounding of both sides (coordinates of size ~10:
// rounding ~1e-15) while being far below every covering radius (>= 1e-4).

#include <blobtree/fields/skeletons.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "support/random.h"

using namespace blobtree;
using LD = long double;

namespace {

constexpr double kTiny = 1e-12;

/// Dense samples of a skeleton and their covering radius.
struct Samples {
    std::vector<Vec3> points;
    double cover = 0;

    double bruteDistance(const Vec3& p) const {
        double best = kInfinity;
        for (const Vec3& s : points) best = std::min(best, (p - s).squaredNorm());
        return std::sqrt(best);
    }
    AABB box() const {
        AABB b;
        for (const Vec3& s : points) b.extend(s);
        return b;
    }
};

Samples segmentSamples(const Vec3& a, const Vec3& b, int n) {
    Samples s;
    for (int i = 0; i <= n; ++i) {
        double t = double(i) / n;
        s.points.push_back((1 - t) * a + t * b);
    }
    s.cover = 0.5 * (b - a).norm() / n;
    return s;
}

/// Barycentric grid with n steps per edge; every point of the triangle is inside a grid
/// triangle of diameter (longest edge) / n, so within that of a sample.
Samples triangleSamples(const Vec3& a, const Vec3& b, const Vec3& c, int n) {
    Samples s;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j)
            s.points.push_back(a + (double(i) / n) * (b - a) + (double(j) / n) * (c - a));
    double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    s.cover = longest / n;
    return s;
}

/// Distance from p to the segment [a, b] in long double (clamped projection; a point if a = b).
LD segmentDistanceLD(const Vec3& a, const Vec3& b, const Vec3& p) {
    Eigen::Matrix<LD, 3, 1> A = a.cast<LD>(), B = b.cast<LD>(), P = p.cast<LD>();
    Eigen::Matrix<LD, 3, 1> e = B - A;
    LD len2 = e.squaredNorm();
    LD t = len2 > 0 ? std::min<LD>(1, std::max<LD>(0, (P - A).dot(e) / len2)) : 0;
    return (P - (A + t * e)).norm();
}

/// Winding number of a closed 2D polygon about q (Sunday's algorithm): nonzero inside.
int windingNumber(const std::vector<Vec2>& poly, const Vec2& q) {
    int wn = 0;
    std::size_t n = poly.size();
    for (std::size_t i = 0; i < n; ++i) {
        const Vec2& p0 = poly[i];
        const Vec2& p1 = poly[(i + 1) % n];
        double side = (p1.x() - p0.x()) * (q.y() - p0.y()) - (q.x() - p0.x()) * (p1.y() - p0.y());
        if (p0.y() <= q.y()) {
            if (p1.y() > q.y() && side > 0) ++wn;
        } else if (p1.y() <= q.y() && side < 0) {
            --wn;
        }
    }
    return wn;
}

/// A planar polygon given in 2D and placed in 3D by x -> R (x, y, 0) + t.
struct PlacedPolygon {
    std::string name;
    std::vector<Vec2> poly;
    Mat3 R = Mat3::Identity();
    Vec3 t = Vec3::Zero();
    bool convex = false;

    Vec3 place(const Vec2& x) const { return R * Vec3(x.x(), x.y(), 0) + t; }
    Vec3 normal() const { return R.col(2); }  // counter-clockwise 2D order
    std::vector<Vec3> vertices3() const {
        std::vector<Vec3> v;
        for (const Vec2& x : poly) v.push_back(place(x));
        return v;
    }
    /// Inside grid with spacing g plus the boundary every g / 2: a point of the polygon lies
    /// in a grid cell; if a corner of that cell is inside it is within g sqrt 2, else the
    /// boundary crosses the cell and a boundary sample is within g sqrt 2 + g / 4.
    Samples samples(double g) const {
        Samples s;
        Vec2 lo = poly[0], hi = poly[0];
        for (const Vec2& x : poly) {
            lo = lo.cwiseMin(x);
            hi = hi.cwiseMax(x);
        }
        for (double x = lo.x(); x <= hi.x() + g; x += g)
            for (double y = lo.y(); y <= hi.y() + g; y += g)
                if (windingNumber(poly, Vec2(x, y)) != 0) s.points.push_back(place(Vec2(x, y)));
        for (std::size_t i = 0; i < poly.size(); ++i) {
            Vec2 p0 = poly[i], p1 = poly[(i + 1) % poly.size()];
            int m = std::max(1, int(std::ceil((p1 - p0).norm() / (0.5 * g))));
            for (int j = 0; j <= m; ++j) s.points.push_back(place(p0 + (double(j) / m) * (p1 - p0)));
        }
        s.cover = g * std::sqrt(2.0) + 0.25 * g;
        return s;
    }
    /// Distance from a point of the polygon's plane (in 2D) to its boundary.
    double boundaryDistance2(const Vec2& q) const {
        double best = kInfinity;
        for (std::size_t i = 0; i < poly.size(); ++i) {
            Vec2 p0 = poly[i], p1 = poly[(i + 1) % poly.size()];
            Vec2 e = p1 - p0;
            double f = std::min(1.0, std::max(0.0, (q - p0).dot(e) / e.squaredNorm()));
            best = std::min(best, (q - (p0 + f * e)).norm());
        }
        return best;
    }
};

Mat3 randomRotation(std::mt19937_64& rng) {
    testing::Normal g(0, 1);
    testing::Uniform ang(0, 2 * kPi);
    Vec3 axis(g(rng), g(rng), g(rng));
    return Eigen::AngleAxis<double>(ang(rng), axis.normalized()).toRotationMatrix();
}

Vec3 randomIn(const AABB& b, std::mt19937_64& rng) {
    testing::Uniform u(0, 1);
    return Vec3(b.lo.x() + u(rng) * (b.hi.x() - b.lo.x()), b.lo.y() + u(rng) * (b.hi.y() - b.lo.y()),
                b.lo.z() + u(rng) * (b.hi.z() - b.lo.z()));
}

/// Distance, closest point and bounds of one query against the samples.
/// @p onSkeleton checks independently that a point lies on the skeleton.
template <typename S>
void checkQuery(const S& s, const Samples& samples, const Vec3& p,
                const std::function<bool(const Vec3&)>& onSkeleton) {
    INFO("p = (" << p.x() << ", " << p.y() << ", " << p.z() << ")");
    Vec3 q;
    double d2 = s.distanceSquared(p, q);
    double d = s.distance(p);
    REQUIRE(std::isfinite(d2));
    CHECK(std::fabs(std::sqrt(d2) - d) <= kTiny);
    double bf = samples.bruteDistance(p);
    CHECK(d <= bf + kTiny);
    CHECK(bf - d <= samples.cover + kTiny);
    // The closest point is on the skeleton, at the distance
    Vec3 cq = s.closestPoint(p);
    CHECK((cq - q).norm() <= kTiny);
    CHECK(onSkeleton(q));
    CHECK(std::fabs((p - q).norm() - d) <= kTiny);
}

/// Gradient of the distance against central differences, away from the skeleton and from
/// kinks. Step h = 1e-6: truncation h^2 |d'''| / 6 (|d'''| <= 3 / d^2 <= 1200 here) and
/// rounding 1e-15 / h, both below 1e-8; tolerance 1e-6. A stencil whose closest points jump
/// (the medial axis) is skipped; the caller bounds how many are.
template <typename S>
bool checkGradient(const S& s, const Vec3& p) {
    const double h = 1e-6;
    Vec3 fd;
    for (int i = 0; i < 3; ++i) {
        Vec3 e = Vec3::Zero();
        e[i] = h;
        if ((s.closestPoint(p + e) - s.closestPoint(p - e)).norm() > 1e-3) return false;
        fd[i] = (s.distance(p + e) - s.distance(p - e)) / (2 * h);
    }
    INFO("p = (" << p.x() << ", " << p.y() << ", " << p.z() << ")");
    Vec3 g = s.distanceGradient(p);
    CHECK((g - fd).norm() <= 1e-6);
    CHECK(std::fabs(g.norm() - 1) <= 1e-12);
    return true;
}

/// distanceRange over random boxes contains the distances of many points of each box, and is
/// no looser than the Lipschitz bound around the box centre.
template <typename S>
void checkDistanceRange(const S& s, const AABB& around, std::mt19937_64& rng,
                        const std::function<void(const AABB&, const Interval&)>& extra = {},
                        double tiny = kTiny) {
    testing::Uniform u01(0, 1);
    for (int trial = 0; trial < 150; ++trial) {
        Vec3 c = randomIn(around, rng);
        Vec3 half;
        for (int i = 0; i < 3; ++i) half[i] = std::pow(10.0, -6 + 6.5 * u01(rng));
        if (trial % 10 == 1) half = Vec3::Zero();                     // a point
        if (trial % 10 == 2) half[trial % 3] = 0;                      // flat
        if (trial % 10 == 3) half = Vec3::Constant(0.5 * around.diagonal());  // everything
        AABB box(c - half, c + half);
        INFO("trial " << trial << " box (" << box.lo.transpose() << ") - (" << box.hi.transpose() << ")");
        Interval r = s.distanceRange(box);
        REQUIRE(r.lo <= r.hi);
        CHECK(r.lo >= 0);
        CHECK(std::isfinite(r.hi));
        for (int i = 0; i < 200; ++i) {
            Vec3 p = i < 8 ? box.corner(i) : (i == 8 ? box.center() : randomIn(box, rng));
            double d = s.distance(p);
            INFO("sample " << i << " d = " << d);
            CHECK(r.contains(d));
        }
        double dc = s.distance(box.center()), hd = 0.5 * box.diagonal();
        CHECK(r.lo >= dc - hd - tiny);
        CHECK(r.hi <= dc + hd + tiny);
        if (extra) extra(box, r);
    }
    // Unbounded and empty boxes
    Interval e = s.distanceRange(AABB::entire());
    CHECK(e.lo == 0);
    CHECK(std::isinf(e.hi));
}

/// For convex skeletons: the upper end is the corner maximum (up to rounding).
template <typename S>
std::function<void(const AABB&, const Interval&)> cornerMaxIsTight(const S& s, double tiny = kTiny) {
    return [&s, tiny](const AABB& box, const Interval& r) {
        double m = 0;
        for (int i = 0; i < 8; ++i) m = std::max(m, s.distance(box.corner(i)));
        CHECK(r.hi <= m * (1 + 1e-12) + tiny);
    };
}

/// bounds() contains every sample and is no larger than the samples' box plus the cover.
template <typename S>
void checkBounds(const S& s, const Samples& samples) {
    AABB b = s.bounds();
    for (const Vec3& p : samples.points) CHECK(b.inflated(kTiny).contains(p));
    CHECK(samples.box().inflated(samples.cover + kTiny).containsBox(b));
}

}  // namespace

TEST_CASE("skeleton names", "[skeletons]") {
    CHECK(std::string(skeletonName(SkeletonType::Point)) == "point");
    CHECK(std::string(skeletonName(SkeletonType::Segment)) == "segment");
    CHECK(std::string(skeletonName(SkeletonType::Triangle)) == "triangle");
    CHECK(std::string(skeletonName(SkeletonType::Polygon)) == "polygon");
    CHECK(std::string(skeletonName(SkeletonType::Circle)) == "circle");
    CHECK(std::string(skeletonName(SkeletonType::Box)) == "box");
}

TEST_CASE("point skeleton", "[skeletons]") {
    std::mt19937_64 rng(101);
    PointSkeleton s{Vec3(0.3, -1.2, 2.5)};
    Samples samples;
    samples.points = {s.center};
    AABB around = AABB::around(s.center, 3);
    for (int i = 0; i < 300; ++i) {
        Vec3 p = i == 0 ? s.center : randomIn(around, rng);
        checkQuery(s, samples, p, [&](const Vec3& q) { return q == s.center; });
        if ((p - s.center).norm() > 0.05) checkGradient(s, p);
    }
    CHECK(s.distanceGradient(s.center) == Vec3::Zero());
    checkBounds(s, samples);
    // The range is exact up to rounding: [distance to the box, to its farthest corner]
    checkDistanceRange(s, around, rng, [&](const AABB& box, const Interval& r) {
        Vec3 clamped = s.center.cwiseMax(box.lo).cwiseMin(box.hi);
        double dmin = (clamped - s.center).norm(), dmax = 0;
        for (int i = 0; i < 8; ++i) dmax = std::max(dmax, (box.corner(i) - s.center).norm());
        CHECK(r.lo >= dmin * (1 - 1e-14) - 1e-300);
        CHECK(r.hi <= dmax * (1 + 1e-14));
        CHECK(r.contains(dmin));
        CHECK(r.contains(dmax));
    });
}

TEST_CASE("segment skeleton", "[skeletons]") {
    std::mt19937_64 rng(102);
    testing::Uniform u(-1, 1);
    std::vector<SegmentSkeleton> segs = {
        {Vec3(0, 0, 0), Vec3(2, 0, 0)},
        {Vec3(-1.5, 0.5, 2), Vec3(1, -2, 0.25)},
        {Vec3(1e3, 1e3, 1e3), Vec3(1e3 + 1, 1e3 - 0.5, 1e3 + 0.25)},  // far from the origin
        {Vec3(0.5, 0.5, 0.5), Vec3(0.5, 0.5, 0.5)},                    // zero length
    };
    for (std::size_t si = 0; si < segs.size(); ++si) {
        const SegmentSkeleton& s = segs[si];
        INFO("segment " << si);
        Samples samples = segmentSamples(s.a, s.b, 20000);
        // Coordinates of 1e3: rounding 1e3 times larger
        double tiny = kTiny * std::max(1.0, s.a.cwiseAbs().maxCoeff());
        auto on = [&](const Vec3& q) {
            Vec3 ab = s.b - s.a;
            double len2 = ab.squaredNorm();
            double t = len2 > 0 ? (q - s.a).dot(ab) / len2 : 0;
            return t >= -1e-12 && t <= 1 + 1e-12 && (q - (s.a + t * ab)).norm() <= tiny;
        };
        AABB around = s.bounds().inflated(2);
        std::vector<Vec3> queries;
        for (int i = 0; i < 300; ++i) queries.push_back(randomIn(around, rng));
        for (double t : {0.0, 1.0, 0.5, 0.25, -0.5, 1.5}) queries.push_back(s.a + t * (s.b - s.a));
        for (int i = 0; i < 20; ++i) queries.push_back(samples.points[rng() % samples.points.size()]);
        // Perpendicular offsets from interior points and beyond the ends
        Vec3 dir = (s.b - s.a).norm() > 0 ? Vec3((s.b - s.a).normalized()) : Vec3::UnitX();
        Vec3 perp = dir.unitOrthogonal();
        for (double t : {0.1, 0.7}) queries.push_back(s.a + t * (s.b - s.a) + 0.3 * perp);
        queries.push_back(s.b + 0.3 * dir + 0.2 * perp);
        for (const Vec3& p : queries) {
            if (si == 2) {
                // Far from the origin the brute force and the code round at 1e3 ulps
                double d = s.distance(p), bf = samples.bruteDistance(p);
                CHECK(d <= bf + tiny);
                CHECK(bf - d <= samples.cover + tiny);
                CHECK(on(s.closestPoint(p)));
                continue;
            }
            checkQuery(s, samples, p, on);
        }
        // On the segment the distance is 0 up to rounding, and the gradient is zero there
        if (si != 3) {
            CHECK(s.distance(s.a + 0.3 * (s.b - s.a)) <= tiny);
        }
        CHECK(s.distanceGradient(s.a) == Vec3::Zero());
        CHECK(s.distanceGradient(s.b) == Vec3::Zero());
        int tested = 0, total = 0;
        for (int i = 0; i < 200; ++i) {
            Vec3 p = randomIn(around, rng);
            if (s.distance(p) < 0.05) continue;
            ++total;
            tested += checkGradient(s, p);
        }
        CHECK(tested == total);  // convex: no kinks off the segment
        checkBounds(s, samples);
        checkDistanceRange(s, around, rng, cornerMaxIsTight(s, tiny), tiny);
    }
    // Zero-length: the point
    SegmentSkeleton z{Vec3(1, 2, 3), Vec3(1, 2, 3)};
    CHECK(z.distance(Vec3(1, 2, 5)) == 2);
    CHECK(z.closestPoint(Vec3(4, 2, 3)) == Vec3(1, 2, 3));
    CHECK((z.distanceGradient(Vec3(1, 2, 5)) - Vec3(0, 0, 1)).norm() <= 1e-15);
    // Closest point exact at the ends
    SegmentSkeleton e{Vec3(0.1, 0.2, 0.3), Vec3(0.7, -0.3, 1.9)};
    CHECK(e.closestPoint(Vec3(-5, 0, 0)) == e.a);
    CHECK(e.closestPoint(e.b + Vec3(1, 1, 1)) == e.b);
}

TEST_CASE("triangle skeleton", "[skeletons]") {
    std::mt19937_64 rng(103);
    testing::Uniform u(-1.5, 1.5);
    struct Tri {
        std::string name;
        TriangleSkeleton t;
        bool degenerate;
    };
    std::vector<Tri> tris = {
        {"right", {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 1.5, 0)}, false},
        {"obtuse", {Vec3(-1, 0.2, 0.1), Vec3(1.5, -0.3, 0.4), Vec3(2.5, 0.4, 0.6)}, false},
        {"sliver", {Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0.3, 1e-3, 1e-3)}, false},
        {"collinear", {Vec3(-1, 0, 0.5), Vec3(1, 0, 0.5), Vec3(0.2, 0, 0.5)}, true},
        {"coincident", {Vec3(0.5, 0.5, 0), Vec3(0.5, 0.5, 0), Vec3(1.5, -0.5, 1)}, true},
        {"point", {Vec3(0.2, 0.1, 0.4), Vec3(0.2, 0.1, 0.4), Vec3(0.2, 0.1, 0.4)}, true},
    };
    for (int i = 0; i < 4; ++i) {
        tris.push_back({"random " + std::to_string(i),
                        {Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng)),
                         Vec3(u(rng), u(rng), u(rng))},
                        false});
    }
    for (const Tri& tri : tris) {
        const TriangleSkeleton& s = tri.t;
        INFO(tri.name);
        Samples samples = triangleSamples(s.a, s.b, s.c, 200);
        // Independent on-triangle test: least-squares barycentrics in long double
        auto on = [&](const Vec3& q) {
            Eigen::Matrix<LD, 3, 1> e0 = (s.b - s.a).cast<LD>(), e1 = (s.c - s.a).cast<LD>(),
                                    r = (q - s.a).cast<LD>();
            LD m00 = e0.dot(e0), m01 = e0.dot(e1), m11 = e1.dot(e1);
            LD det = m00 * m11 - m01 * m01;
            if (!(det > 1e-20L * m00 * m11)) return samples.bruteDistance(q) <= samples.cover;
            LD v = (m11 * e0.dot(r) - m01 * e1.dot(r)) / det;
            LD w = (m00 * e1.dot(r) - m01 * e0.dot(r)) / det;
            Eigen::Matrix<LD, 3, 1> back = v * e0 + w * e1 - r;
            return v >= -1e-9L && w >= -1e-9L && v + w <= 1 + 1e-9L && back.norm() <= kTiny;
        };
        AABB around = s.bounds().inflated(1.5);
        std::vector<Vec3> queries;
        for (int i = 0; i < 250; ++i) queries.push_back(randomIn(around, rng));
        // Vertices, edge points, on the triangle, above it
        for (const Vec3& v : {s.a, s.b, s.c}) queries.push_back(v);
        for (double t : {0.0, 0.3, 0.5, 1.0}) {
            queries.push_back(s.a + t * (s.b - s.a));
            queries.push_back(s.b + t * (s.c - s.b));
            queries.push_back(s.c + t * (s.a - s.c));
        }
        for (int i = 0; i < 20; ++i) queries.push_back(samples.points[rng() % samples.points.size()]);
        Vec3 n = (s.b - s.a).cross(s.c - s.a);
        Vec3 nu = n.norm() > 0 ? Vec3(n.normalized()) : Vec3::UnitZ();
        Vec3 centroid = (s.a + s.b + s.c) / 3;
        for (double h : {1e-9, 0.01, 0.5, -0.7}) queries.push_back(centroid + h * nu);
        // In the plane, outside: every edge and vertex region
        testing::Uniform st(-1, 2);
        for (int i = 0; i < 60; ++i) queries.push_back(s.a + st(rng) * (s.b - s.a) + st(rng) * (s.c - s.a));
        for (const Vec3& p : queries) {
            checkQuery(s, samples, p, on);
            // A degenerate triangle is the union of its edges: exact closed form
            if (tri.degenerate) {
                LD ref = std::min({segmentDistanceLD(s.a, s.b, p), segmentDistanceLD(s.b, s.c, p),
                                   segmentDistanceLD(s.c, s.a, p)});
                CHECK(std::fabs(s.distance(p) - ref) <= kTiny);
            }
        }

        // On the triangle: distance 0, zero gradient
        CHECK(s.distance(centroid) <= kTiny);
        CHECK(s.distanceGradient(s.a) == Vec3::Zero());
        int tested = 0, total = 0;
        for (int i = 0; i < 150; ++i) {
            Vec3 p = randomIn(around, rng);
            if (s.distance(p) < 0.05) continue;
            ++total;
            tested += checkGradient(s, p);
        }
        CHECK(tested == total);  // convex: no kinks off the triangle
        checkBounds(s, samples);
        checkDistanceRange(s, around, rng, cornerMaxIsTight(s));
    }
    // Above the interior: the height exactly (closed form)
    TriangleSkeleton flat{Vec3(0, 0, 0), Vec3(4, 0, 0), Vec3(0, 4, 0)};
    CHECK(flat.distance(Vec3(1, 1, 0.75)) == 0.75);
    CHECK(flat.distance(Vec3(1, 1, -1e-8)) == 1e-8);
    CHECK(flat.distance(Vec3(1, 1, 0)) == 0);
    CHECK(flat.distanceGradient(Vec3(1, 1, 0)) == Vec3::Zero());
    CHECK((flat.distanceGradient(Vec3(1, 1, -2)) - Vec3(0, 0, -1)).norm() <= 1e-15);
    // Edge and vertex regions (closed forms)
    CHECK(std::fabs(flat.distance(Vec3(2, -3, 4)) - 5) <= 1e-15);
    CHECK(std::fabs(flat.distance(Vec3(-3, -4, 0)) - 5) <= 1e-15);
    CHECK(std::fabs(flat.distance(Vec3(3, 3, 0)) - std::sqrt(2.0)) <= 1e-15);
    // No NaN for degenerate triangles anywhere
    for (const Tri& tri : tris)
        for (int i = 0; i < 100; ++i) CHECK_FALSE(std::isnan(tri.t.distance(Vec3(u(rng), u(rng), u(rng)))));
}

TEST_CASE("polygon skeleton: frame and convexity", "[skeletons]") {
    std::vector<Vec3> sq = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
    PolygonSkeleton p = PolygonSkeleton::make(sq);
    CHECK((p.normal - Vec3(0, 0, 1)).norm() <= 1e-15);
    CHECK(p.convex);
    std::vector<Vec3> cw(sq.rbegin(), sq.rend());
    PolygonSkeleton q = PolygonSkeleton::make(cw);
    CHECK((q.normal - Vec3(0, 0, -1)).norm() <= 1e-15);
    CHECK(q.convex);
    std::mt19937_64 rng(104);
    for (int trial = 0; trial < 50; ++trial) {
        INFO("trial " << trial);
        Mat3 R = randomRotation(rng);
        Vec3 t(1, -2, 3);
        std::vector<Vec3> v;
        // A regular hexagon with one collinear extra vertex (still convex)
        for (int i = 0; i < 6; ++i) {
            double a = i * kPi / 3;
            v.push_back(R * Vec3(std::cos(a), std::sin(a), 0) + t);
            if (i == 0) {
                double b = kPi / 3;
                v.push_back(R * Vec3(0.5 * (1 + std::cos(b)), 0.5 * std::sin(b), 0) + t);
            }
        }
        PolygonSkeleton h = PolygonSkeleton::make(v);
        CHECK((h.normal - R.col(2)).norm() <= 1e-12);
        CHECK(std::fabs(h.u.norm() - 1) <= 1e-15);
        CHECK(std::fabs(h.v.norm() - 1) <= 1e-15);
        CHECK(std::fabs(h.u.dot(h.v)) <= 1e-15);
        CHECK(std::fabs(h.u.dot(h.normal)) <= 1e-15);
        CHECK((h.u.cross(h.v) - h.normal).norm() <= 1e-15);
        // The collinear vertex makes a zero turn, which rounding may make slightly negative;
        // a regular hexagon without it is convex for sure
        std::vector<Vec3> hex = v;
        hex.erase(hex.begin() + 1);
        CHECK(PolygonSkeleton::make(hex).convex);
        // L shape: not convex
        std::vector<Vec3> L;
        for (Vec2 x : {Vec2(0, 0), Vec2(2, 0), Vec2(2, 1), Vec2(1, 1), Vec2(1, 2), Vec2(0, 2)})
            L.push_back(R * Vec3(x.x(), x.y(), 0) + t);
        PolygonSkeleton l = PolygonSkeleton::make(L);
        CHECK_FALSE(l.convex);
        CHECK((l.normal - R.col(2)).norm() <= 1e-12);
    }
}

TEST_CASE("polygon skeleton: distances", "[skeletons]") {
    std::mt19937_64 rng(105);
    std::vector<PlacedPolygon> polys;
    polys.push_back({"square", {Vec2(0, 0), Vec2(2, 0), Vec2(2, 2), Vec2(0, 2)}, Mat3::Identity(),
                     Vec3::Zero(), true});
    {
        PlacedPolygon h{"hexagon", {}, randomRotation(rng), Vec3(0.5, -1, 2), true};
        for (int i = 0; i < 6; ++i) h.poly.push_back(1.5 * Vec2(std::cos(i * kPi / 3), std::sin(i * kPi / 3)));
        polys.push_back(h);
    }
    polys.push_back({"L", {Vec2(0, 0), Vec2(2, 0), Vec2(2, 1), Vec2(1, 1), Vec2(1, 2), Vec2(0, 2)},
                     randomRotation(rng), Vec3(-1, 0.5, 0.25), false});
    {
        PlacedPolygon s{"star", {}, randomRotation(rng), Vec3(0, 0, 1), false};
        for (int i = 0; i < 10; ++i) {
            double r = i % 2 ? 0.8 : 2.0, a = i * kPi / 5 + 0.1;
            s.poly.push_back(r * Vec2(std::cos(a), std::sin(a)));
        }
        polys.push_back(s);
    }
    // Clockwise order: the normal flips, the distances do not change
    polys.push_back({"clockwise L", {Vec2(0, 2), Vec2(1, 2), Vec2(1, 1), Vec2(2, 1), Vec2(2, 0), Vec2(0, 0)},
                     randomRotation(rng), Vec3(0.3, 0.3, -0.3), false});

    for (const PlacedPolygon& pp : polys) {
        INFO(pp.name);
        PolygonSkeleton s = PolygonSkeleton::make(pp.vertices3());
        CHECK(s.convex == pp.convex);
        double area2 = 0;  // orientation of the 2D polygon
        for (std::size_t i = 0; i < pp.poly.size(); ++i) {
            const Vec2& a = pp.poly[i];
            const Vec2& b = pp.poly[(i + 1) % pp.poly.size()];
            area2 += a.x() * b.y() - a.y() * b.x();
        }
        Vec3 n = area2 > 0 ? pp.normal() : Vec3(-pp.normal());
        CHECK((s.normal - n).norm() <= 1e-12);
        Samples samples = pp.samples(0.01);
        Mat3 Rt = pp.R.transpose();
        auto to2 = [&](const Vec3& x) {
            Vec3 l = Rt * (x - pp.t);
            return std::make_pair(Vec2(l.x(), l.y()), l.z());
        };
        auto on = [&](const Vec3& q) {
            auto [q2, h] = to2(q);
            if (std::fabs(h) > kTiny) return false;
            return windingNumber(pp.poly, q2) != 0 || pp.boundaryDistance2(q2) <= kTiny;
        };
        AABB around = s.bounds().inflated(1.5);
        std::vector<Vec3> queries;
        for (int i = 0; i < 200; ++i) queries.push_back(randomIn(around, rng));
        // Vertices, edge points, in-plane points inside and outside, above inside points
        testing::Uniform u2(-3, 3);
        for (const Vec2& x : pp.poly) queries.push_back(pp.place(x));
        for (std::size_t i = 0; i < pp.poly.size(); ++i)
            queries.push_back(pp.place(0.5 * (pp.poly[i] + pp.poly[(i + 1) % pp.poly.size()])));
        for (int i = 0; i < 80; ++i) queries.push_back(pp.place(Vec2(u2(rng), u2(rng))));
        for (int i = 0; i < 20; ++i) {
            Vec3 sp = samples.points[rng() % samples.points.size()];
            queries.push_back(sp);
            queries.push_back(sp + (0.1 + i * 0.05) * s.normal);
        }
        for (const Vec3& p : queries) checkQuery(s, samples, p, on);

        int tested = 0, total = 0;
        for (int i = 0; i < 150; ++i) {
            Vec3 p = randomIn(around, rng);
            if (s.distance(p) < 0.05) continue;
            ++total;
            tested += checkGradient(s, p);
        }
        if (pp.convex) CHECK(tested == total);
        CHECK(tested >= 0.9 * total);  // the medial axis is thin
        CHECK(s.distanceGradient(queries[200]) == Vec3::Zero());  // a vertex
        checkBounds(s, samples);
        if (pp.convex)
            checkDistanceRange(s, around, rng, cornerMaxIsTight(s));
        else
            checkDistanceRange(s, around, rng);
    }

    // Closed forms for the L: above the notch (the missing square [1,2]^2) the nearest point
    // is on an edge of the notch, not in the plane below; at the notch's centre the two
    // notch edges tie at 0.5, nearer than the reflex corner (sqrt 0.5)
    PolygonSkeleton L = PolygonSkeleton::make({Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(2, 1, 0),
                                               Vec3(1, 1, 0), Vec3(1, 2, 0), Vec3(0, 2, 0)});
    CHECK(L.distance(Vec3(1.5, 1.5, 0)) == 0.5);
    CHECK(std::fabs(L.distance(Vec3(1.5, 1.5, 1)) - std::sqrt(1.25)) <= 1e-15);
    CHECK(std::fabs(L.distance(Vec3(1.75, 1.5, 0)) - 0.5) <= 1e-15);
    CHECK(std::fabs(L.distance(Vec3(1.25, 1.75, 0)) - 0.25) <= 1e-15);
    // The notch corner (2, 2) is not part of the L: (1, 2) and (2, 1) tie at sqrt 2.5
    CHECK(std::fabs(L.distance(Vec3(2.5, 2.5, 0)) - std::sqrt(2.5)) <= 1e-15);
    CHECK(L.distance(Vec3(0.5, 1.5, 0.25)) == 0.25);
    CHECK(L.distance(Vec3(1.5, 0.5, -0.25)) == 0.25);
    CHECK(L.projectsInside(Vec3(0.5, 0.5, 7)));
    CHECK_FALSE(L.projectsInside(Vec3(1.5, 1.5, 0)));
}

TEST_CASE("circle skeleton", "[skeletons]") {
    std::mt19937_64 rng(106);
    testing::Normal g(0, 1);
    std::vector<CircleSkeleton> circles = {
        {Vec3(0, 0, 0), Vec3(0, 0, 1), 1.0},
        {Vec3(0.5, -1, 2), Vec3(0, 0, -1), 0.75},  // n.z < 0 takes the other branch of the basis
        {Vec3(1, 2, 3), Vec3(1, 0, 0), 2.0},
    };
    for (int i = 0; i < 3; ++i)
        circles.push_back({Vec3(g(rng), g(rng), g(rng)), Vec3(g(rng), g(rng), g(rng)).normalized(),
                           0.5 + std::fabs(g(rng))});
    for (std::size_t ci = 0; ci < circles.size(); ++ci) {
        const CircleSkeleton& s = circles[ci];
        INFO("circle " << ci);
        // Test's own frame of the plane
        Vec3 e1 = s.normal.unitOrthogonal(), e2 = s.normal.cross(e1);
        const int n = 20000;
        Samples samples;
        for (int i = 0; i < n; ++i) {
            double a = 2 * kPi * i / n;
            samples.points.push_back(s.center + s.radius * (std::cos(a) * e1 + std::sin(a) * e2));
        }
        samples.cover = kPi * s.radius / n;  // half the arc between samples
        auto on = [&](const Vec3& q) {
            Vec3 w = q - s.center;
            return std::fabs(w.norm() - s.radius) <= kTiny && std::fabs(w.dot(s.normal)) <= kTiny;
        };
        AABB around = s.bounds().inflated(1.5);
        std::vector<Vec3> queries;
        for (int i = 0; i < 250; ++i) queries.push_back(randomIn(around, rng));
        for (int i = 0; i < 20; ++i) queries.push_back(samples.points[rng() % n]);
        // On the axis (every circle point is closest), in the plane inside and outside
        for (double h : {0.0, 0.5, -2.0, 1e-8}) queries.push_back(s.center + h * s.normal);
        for (double r : {0.1, 0.9, 1.1, 3.0}) queries.push_back(s.center + r * s.radius * e1);
        for (const Vec3& p : queries) checkQuery(s, samples, p, on);
        // On the axis: sqrt(r^2 + h^2)
        for (double h : {0.0, 0.5, -2.0}) {
            INFO("axis h = " << h);
            double d = s.distance(s.center + h * s.normal);
            CHECK(std::fabs(d - std::hypot(s.radius, h)) <= kTiny);
            Vec3 q = s.closestPoint(s.center + h * s.normal);
            CHECK(on(q));
            CHECK(q == s.closestPoint(s.center + h * s.normal));  // deterministic
        }
        int tested = 0, total = 0;
        for (int i = 0; i < 200; ++i) {
            Vec3 p = randomIn(around, rng);
            Vec3 w = p - s.center;
            // Away from the circle and from the axis (the medial axis)
            if (s.distance(p) < 0.05 || (w - w.dot(s.normal) * s.normal).norm() < 0.05) continue;
            ++total;
            tested += checkGradient(s, p);
        }
        CHECK(tested == total);
        checkBounds(s, samples);
        checkDistanceRange(s, around, rng);
    }
    // The box of an axis-aligned circle is exact (up to the rounding-out)
    CircleSkeleton c{Vec3(1, 2, 3), Vec3(0, 1, 0), 2};
    AABB b = c.bounds();
    CHECK((b.lo - Vec3(-1, 2, 1)).norm() <= 1e-14);
    CHECK((b.hi - Vec3(3, 2, 5)).norm() <= 1e-14);
}

TEST_CASE("box skeleton", "[skeletons]") {
    std::mt19937_64 rng(107);
    std::vector<BoxSkeleton> boxes = {
        {Vec3(0, 0, 0), Vec3(1, 1, 1)},
        {Vec3(-1.5, 0.25, -0.5), Vec3(0.5, 0.75, 2)},
        {Vec3(0, 0, 0), Vec3(2, 1, 0)},  // flat: a rectangle
    };
    for (std::size_t bi = 0; bi < boxes.size(); ++bi) {
        const BoxSkeleton& s = boxes[bi];
        INFO("box " << bi);
        // 3D grid including the faces; cover: half a cell diagonal
        const int n = 30;
        Samples samples;
        Vec3 ext = s.hi - s.lo;
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j)
                for (int k = 0; k < n; ++k)
                    samples.points.push_back(s.lo + Vec3(ext.x() * i / (n - 1), ext.y() * j / (n - 1),
                                                          ext.z() * k / (n - 1)));
        samples.cover = 0.5 * ext.norm() / (n - 1);
        auto on = [&](const Vec3& q) { return AABB(s.lo, s.hi).inflated(kTiny).contains(q); };
        AABB around = s.bounds().inflated(1.5);
        std::vector<Vec3> queries;
        for (int i = 0; i < 250; ++i) queries.push_back(randomIn(around, rng));
        for (int i = 0; i < 8; ++i) queries.push_back(AABB(s.lo, s.hi).corner(i));
        for (int i = 0; i < 30; ++i) queries.push_back(randomIn(AABB(s.lo, s.hi), rng));  // inside
        for (const Vec3& p : queries) checkQuery(s, samples, p, on);
        // Inside: distance 0, zero gradient
        Vec3 mid = 0.5 * (s.lo + s.hi);
        CHECK(s.distance(mid) == 0);
        CHECK(s.distanceGradient(mid) == Vec3::Zero());
        // Face, edge and corner regions (closed forms)
        CHECK(s.distance(Vec3(mid.x(), mid.y(), s.hi.z() + 0.5)) == 0.5);
        CHECK(std::fabs(s.distance(s.hi + Vec3(0.3, 0.4, 0)) - 0.5) <= 1e-15);
        CHECK(std::fabs(s.distance(s.lo - Vec3(1, 2, 2)) - 3) <= 1e-15);
        int tested = 0, total = 0;
        for (int i = 0; i < 200; ++i) {
            Vec3 p = randomIn(around, rng);
            if (s.distance(p) < 0.05) continue;
            ++total;
            tested += checkGradient(s, p);
        }
        CHECK(tested == total);  // convex
        checkBounds(s, samples);
        // Lower end: the box-box distance, exact up to rounding
        checkDistanceRange(s, around, rng, [&](const AABB& box, const Interval& r) {
            cornerMaxIsTight(s)(box, r);
            Vec3 gap = (box.lo - s.hi).cwiseMax(s.lo - box.hi).cwiseMax(Vec3::Zero());
            CHECK(r.lo >= gap.norm() * (1 - 1e-14) - 1e-300);
            CHECK(r.contains(gap.norm()));
        });
    }
}
