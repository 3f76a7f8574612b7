#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#include <catch2/catch.hpp>
#include <functional>
#include <map>

using namespace blobtree;

namespace {
std::string fieldOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const InvalidArgument& e) {
        return e.field();
    }
    return "<no error>";
}
}  // namespace

TEST_CASE("builders refuse invalid primitives with the offending field", "[tree]") {
    CHECK(fieldOf([] { point(Vec3::Zero(), -1); }) == "radius");
    CHECK(fieldOf([] { point(Vec3::Zero(), 0); }) == "radius");
    CHECK(fieldOf([] { point(Vec3::Zero(), std::nan("")); }) == "radius");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1, 0); }) == "strength");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1, kInfinity); }) == "strength");
    CHECK(fieldOf([] { point(Vec3(0, kInfinity, 0), 1); }) == "center");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1, 1, KernelSpec::poly(0)); }) == "exponent");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1, 1, KernelSpec::poly(17)); }) == "exponent");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1, 1, KernelSpec::blinn(-2)); }) == "blobbiness");
    CHECK(fieldOf([] { segment(Vec3::Ones(), Vec3::Ones(), 1); }) == "b");
    CHECK(fieldOf([] { triangle(Vec3::Zero(), Vec3::UnitX(), Vec3(2, 0, 0), 1); }) == "vertices");
    CHECK(fieldOf([] { triangle(Vec3::Zero(), Vec3::UnitX(), Vec3(0.5, 1e-300, 0), 1); }) ==
          "vertices");
    // Which vertex is "the" non-coplanar one is a matter of reference plane: any is named.
    CHECK(fieldOf([] {
              polygon({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0.5)}, 1);
          }).rfind("vertices[", 0) == 0);
    CHECK(fieldOf([] {  // a bow tie: edges 0 and 2 cross
              polygon({Vec3(0, 0, 0), Vec3(1, 1, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}, 1);
          }) == "vertices");
    CHECK(fieldOf([] { polygon({Vec3(0, 0, 0), Vec3(1, 0, 0)}, 1); }) == "vertices");
    CHECK(fieldOf([] { circle(Vec3::Zero(), Vec3::Zero(), 1, 1); }) == "normal");
    CHECK(fieldOf([] { circle(Vec3::Zero(), Vec3::UnitZ(), -1, 1); }) == "circle_radius");
    CHECK(fieldOf([] { box(Vec3::Ones(), Vec3::Zero(), 1); }) == "max");
    CHECK(fieldOf([] { implicit(ImplicitShape::sphere(Vec3::Zero(), 0)); }) == "radius");
    CHECK(fieldOf([] { implicit(ImplicitShape::torus(1, -1)); }) == "minor");
    CHECK(fieldOf([] { implicit(ImplicitShape::superellipsoid(0.001, 1)); }) == "exponents[0]");
    CHECK(fieldOf([] { implicit(ImplicitShape::ratioquadric(0.5, 0, 1)); }) == "exponents[1]");
    CHECK(fieldOf([] { implicit(ImplicitShape::polynomial({})); }) == "terms");
    CHECK(fieldOf([] { sum({}); }) == "children");
    CHECK(fieldOf([] { max({Tree()}); }) == "children[0]");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1).scaled(Vec3(1, 0, 1)); }) == "matrix");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1).rotated(Vec3::Zero(), 30); }) == "axis");
    CHECK(fieldOf([] { point(Vec3::Zero(), 1).translated(Vec3(std::nan(""), 0, 0)); }) ==
          "matrix");
}

TEST_CASE("describe counts the expanded tree and the shared nodes", "[tree]") {
    Tree arm = segment(Vec3::Zero(), Vec3::UnitX(), 0.5);
    Tree body = sum({point(Vec3::Zero(), 1), arm, arm.translated(Vec3(0, 2, 0)),
                     max({arm.rotated(Vec3::UnitZ(), 90), implicit(ImplicitShape::sphere(Vec3::Zero(), 1))})});
    TreeInfo info = describe(body);
    std::map<std::string, std::uint64_t> c(info.counts.begin(), info.counts.end());
    CHECK(c["segment"] == 3);
    CHECK(c["point"] == 1);
    CHECK(c["sphere"] == 1);
    CHECK(c["transform"] == 2);
    CHECK(c["sum"] == 1);
    CHECK(c["max"] == 1);
    // sum, point, arm, two transforms, max, sphere; the arm is expanded three times.
    CHECK(info.uniqueNodes == 7);
    CHECK(info.expandedNodes == 9);
    CHECK(info.sharedNodes == 1);
    CHECK(info.depth == 4);  // sum -> max -> transform -> segment
}

TEST_CASE("a doubling chain of shared subtrees counts 2^k leaves without expanding", "[tree]") {
    Tree t = point(Vec3::Zero(), 1);
    for (int i = 0; i < 80; ++i) t = sum({t, t.translated(Vec3(1, 0, 0))});
    TreeInfo info = describe(t);
    CHECK(info.uniqueNodes == 1 + 80 * 2);
    std::map<std::string, std::uint64_t> c(info.counts.begin(), info.counts.end());
    // 2^80 overflows nothing: counts saturate at the maximum.
    CHECK(c["point"] == std::numeric_limits<std::uint64_t>::max());
}

TEST_CASE("solid bounds follow the operators", "[tree]") {
    FieldParams fp;
    Tree a = point(Vec3::Zero(), 1), b = point(Vec3(3, 0, 0), 1);
    AABB u = solidBounds(a | b, fp.iso, fp);
    CHECK(u.lo.x() <= -1);
    CHECK(u.hi.x() >= 4);
    CHECK(u.hi.x() < 4 + 1e-9);
    AABB i = solidBounds(a & point(Vec3(0.5, 0, 0), 1), fp.iso, fp);
    CHECK(i.lo.x() >= -0.5 - 1e-9);
    CHECK(i.hi.x() <= 1 + 1e-9);
    // A negative primitive bounds nothing; a difference is bounded by its first operand.
    CHECK(solidBounds(point(Vec3::Zero(), 1, -1), fp.iso, fp).empty());
    AABB d = solidBounds(a - b, fp.iso, fp);
    CHECK(d.hi.x() <= 1 + 1e-9);
    // An implicit leaf under a sum is not bounded; alone it is.
    CHECK(!solidBounds(sum({a, implicit(ImplicitShape::sphere(Vec3::Zero(), 1))}), fp.iso, fp).isFinite());
    CHECK(solidBounds(implicit(ImplicitShape::sphere(Vec3::Zero(), 2)), fp.iso, fp).hi.x() >= 2);
    // Transforms move the bounds.
    AABB t = solidBounds(a.translated(Vec3(10, 0, 0)), fp.iso, fp);
    CHECK(t.lo.x() >= 9 - 1e-9);
    CHECK(t.lo.x() <= 9);
}

TEST_CASE("deep chains are built, described, compiled, evaluated and destroyed", "[tree][deep]") {
    const int n = 100000;
    Tree t = point(Vec3::Zero(), 1);
    for (int i = 0; i < n; ++i) {
        if (i % 3 == 0) t = t.translated(Vec3(1e-6, 0, 0));
        else if (i % 3 == 1) t = sum({t, point(Vec3(0, 1e-3 * (i % 100), 0), 0.5, 0.01)});
        else t = max({t, point(Vec3(0, 0, 1), 0.5)});
    }
    TreeInfo info = describe(t);
    CHECK(info.depth == std::uint64_t(n) + 1);
    Program p = compile(t);
    Evaluator e(p);
    Vec3 q(0.05, 0.02, 0.03);
    Real v = e.value(q);
    CHECK(std::isfinite(v));
    Vec3 g;
    CHECK(e.valueAndGradient(q, g) == v);
    CHECK(g.allFinite());
    Interval b = e.bound(AABB(Vec3::Constant(-0.1), Vec3::Constant(0.1)));
    CHECK(b.contains(v));
    Program s = specialize(p, AABB(Vec3::Constant(-0.1), Vec3::Constant(0.1)));
    CHECK(s.stats().clauses < p.stats().clauses);
}
