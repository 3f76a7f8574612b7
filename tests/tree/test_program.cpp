#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#include <catch2/catch.hpp>
#include <iomanip>

#include "../../tree/src/eval_common.h"  // internal: tape layout, opcode table, compactTape
#include "support/random_trees.h"

using namespace blobtree;
using blobtree::testing::RandomTrees;

namespace {

/// Relative agreement for values computed with the operations in a different order
/// (sums reassociated, transforms composed): a few ulps of the magnitudes involved.
bool close(Real a, Real b, Real mag) {
    return a == b || std::fabs(a - b) <= 1e-12 * (1 + mag);  // a == b: equal infinities
}

AABB sampleBox(RandomTrees& r) {
    Vec3 lo = r.vec(2.5);
    return AABB(lo, lo + Vec3(r.uniform(0.05, 1.5), r.uniform(0.05, 1.5), r.uniform(0.05, 1.5)));
}

Vec3 inBox(RandomTrees& r, const AABB& b) {
    return Vec3(r.uniform(b.lo.x(), b.hi.x()), r.uniform(b.lo.y(), b.hi.y()),
                r.uniform(b.lo.z(), b.hi.z()));
}

}  // namespace

TEST_CASE("compiled programs equal the tree on random trees", "[program]") {
    int checked = 0, gradientsChecked = 0;
    for (std::uint64_t seed = 1; seed <= 1200; ++seed) {
        RandomTrees r(seed);
        Tree t = r.tree(int(r.integer(1, 5)));
        FieldParams fp;
        fp.iso = r.uniform(0.2, 0.8);
        CompileOptions opt;
        opt.minInstancePrimitives = std::size_t(r.integer(1, 3));
        Program p = compile(t, fp, opt);
        Evaluator e(p);
        ReferenceEvaluator ref(t, fp);
        std::vector<Vec3> pts;
        for (int i = 0; i < 40; ++i) pts.push_back(r.vec(2.5));
        std::vector<Real> batch(pts.size());
        e.values(pts.data(), pts.size(), batch.data());
        for (std::size_t i = 0; i < pts.size(); ++i) {
            INFO("seed " << seed << " point " << pts[i].transpose());
            Vec3 gr, gc;
            Real vr = ref.valueAndGradient(pts[i], gr);
            Real vc = e.valueAndGradient(pts[i], gc);
            REQUIRE(close(vc, vr, std::fabs(vr) + 1));
            REQUIRE(close(e.value(pts[i]), vr, std::fabs(vr) + 1));
            REQUIRE(close(batch[i], vr, std::fabs(vr) + 1));
            // Gradients of min/max pick one operand; they agree unless two operands tie.
            if ((gr - gc).norm() <= 1e-9 * (1 + gr.norm())) {
                ++gradientsChecked;
            } else {
                // A tie: some other operand has the same value; both gradients are valid
                // one-sided ones. Check by moving off the tie along each gradient.
                Real h = 1e-7;
                Real fr = ref.value(pts[i] + h * gr.normalized());
                Real fc = ref.value(pts[i] + h * gc.normalized());
                CHECK(std::fabs(fr - vr - h * gr.norm()) <= 1e-6 * (1 + gr.norm()) + 1e-9);
                CHECK(std::fabs(fc - vr - h * gc.norm()) <= 1e-6 * (1 + gc.norm()) + 1e-9);
            }
            ++checked;
        }
    }
    CHECK(checked == 1200 * 40);
    CHECK(gradientsChecked > checked * 0.99);
}

TEST_CASE("batched values and gradients equal the tree, gradients bit for bit the point path",
          "[program][batch]") {
    // Points spread over the trees and clustered in small boxes (whose chunks skip the
    // primitives out of reach), on full and on specialised programs
    int checked = 0;
    for (std::uint64_t seed = 1; seed <= 300; ++seed) {
        RandomTrees r(seed * 104729);
        Tree t = r.tree(int(r.integer(1, 5)));
        FieldParams fp;
        fp.iso = r.uniform(0.2, 0.8);
        Program full = compile(t, fp);
        ReferenceEvaluator ref(t, fp);
        AABB box = sampleBox(r);
        Program programs[2] = {full, specialize(full, box)};
        std::vector<Vec3> pts;
        for (int i = 0; i < 70; ++i) pts.push_back(r.vec(2.5));
        for (int i = 0; i < 70; ++i) pts.push_back(inBox(r, box));
        for (int k = 0; k < 2; ++k) {
            Evaluator e(programs[k]);
            // The specialised program is exact inside its box only
            const std::size_t first = k == 0 ? 0 : 70;
            std::vector<Real> values(pts.size() - first), batchValues(values.size());
            std::vector<Vec3> gradients(values.size());
            e.valuesAndGradients(pts.data() + first, values.size(), values.data(),
                                 gradients.data());
            e.values(pts.data() + first, values.size(), batchValues.data());
            for (std::size_t i = 0; i < values.size(); ++i) {
                const Vec3& p = pts[first + i];
                INFO("seed " << seed << " program " << k << " point " << p.transpose());
                Vec3 gp, gr;
                Real vp = e.valueAndGradient(p, gp);
                Real vr = ref.valueAndGradient(p, gr);
                CHECK(values[i] == vp);
                CHECK((gradients[i].array() == gp.array()).all());
                CHECK(close(values[i], vr, std::fabs(vr) + 1));
                CHECK(close(batchValues[i], vr, std::fabs(vr) + 1));
                ++checked;
            }
        }
    }
    CHECK(checked == 300 * 210);
}

TEST_CASE("specialised programs equal the full one inside their box", "[program][specialize]") {
    std::size_t before = 0, after = 0;
    for (std::uint64_t seed = 1; seed <= 400; ++seed) {
        RandomTrees r(seed * 7919);
        Tree t = r.tree(int(r.integer(2, 5)));
        Program p = compile(t);
        Evaluator e(p);
        for (int b = 0; b < 4; ++b) {
            AABB box = sampleBox(r);
            Program s = specialize(p, box);
            before += p.stats().clauses;
            after += s.stats().clauses;
            Evaluator es(s);
            std::vector<Vec3> pts;
            for (int i = 0; i < 30; ++i) pts.push_back(inBox(r, box));
            pts.push_back(box.lo);
            pts.push_back(box.hi);
            std::vector<Real> inBoxValues(pts.size());
            e.valuesInBox(box, pts.data(), pts.size(), inBoxValues.data());
            for (std::size_t i = 0; i < pts.size(); ++i) {
                INFO("seed " << seed << " box " << b << " point " << pts[i].transpose());
                Vec3 g1, g2;
                Real v1 = e.valueAndGradient(pts[i], g1);
                Real v2 = es.valueAndGradient(pts[i], g2);
                INFO("full " << std::setprecision(17) << v1 << " specialised " << v2
                             << " in box " << inBoxValues[i]);
                REQUIRE(close(v1, v2, std::fabs(v1) + 1));
                REQUIRE(close(v1, inBoxValues[i], std::fabs(v1) + 1));
            }
        }
    }
    INFO("clauses before " << before << " after " << after);
    CHECK(after < before);
}

TEST_CASE("interval bounds contain sampled values", "[program][interval]") {
    for (std::uint64_t seed = 1; seed <= 400; ++seed) {
        RandomTrees r(seed * 104729);
        Tree t = r.tree(int(r.integer(1, 5)));
        Program p = compile(t);
        Evaluator e(p);
        for (int b = 0; b < 4; ++b) {
            AABB box = sampleBox(r);
            Interval I = e.bound(box);
            for (int i = 0; i < 50; ++i) {
                Vec3 q = i < 8 ? box.corner(i) : inBox(r, box);
                Real v = e.value(q);
                INFO("seed " << seed << " box " << b << " point " << q.transpose() << " value " << v
                             << " bound [" << I.lo << ", " << I.hi << "]");
                REQUIRE(I.contains(v));
            }
        }
    }
}

TEST_CASE("Lipschitz bounds hold for sampled gradients", "[program][lipschitz]") {
    for (std::uint64_t seed = 1; seed <= 300; ++seed) {
        RandomTrees r(seed * 15485863);
        Tree t = r.tree(int(r.integer(1, 4)));
        Program p = compile(t);
        Evaluator e(p);
        for (int b = 0; b < 3; ++b) {
            AABB box = sampleBox(r);
            Real L = e.lipschitz(box);
            for (int i = 0; i < 40; ++i) {
                Vec3 q = inBox(r, box), g;
                e.valueAndGradient(q, g);
                INFO("seed " << seed << " point " << q.transpose() << " |g| " << g.norm() << " L " << L);
                REQUIRE(g.norm() <= L);
            }
        }
    }
}

TEST_CASE("analytic gradients agree with central differences", "[program][gradient]") {
    // Sums and transforms of every skeleton and kernel: the field is C1 (C2 but on the
    // skeletons' region boundaries). The central difference D(h) then differs from the gradient
    // by at most 2 |D(2h) - D(h)| (Richardson: exactly |D(2h) - D(h)| / 3 where f is smooth on the
    // stencil, at most twice it where a jump of f'' lies inside), plus rounding eps |f| / h.
    int compared = 0;
    for (std::uint64_t seed = 1; seed <= 300; ++seed) {
        RandomTrees r(seed * 31337);
        Tree t = r.tree(int(r.integer(1, 4)), false, true);
        Program p = compile(t);
        Evaluator e(p);
        const Real h = std::cbrt(std::numeric_limits<Real>::epsilon()) * p.scale();
        for (int i = 0; i < 20; ++i) {
            Vec3 q = r.vec(2), g;
            Real f = e.valueAndGradient(q, g);
            if (!std::isfinite(f)) continue;  // on an inverse-square skeleton
            Vec3 c = e.centralGradient(q), c2;
            Real fmax = std::fabs(f);
            for (int k = 0; k < 3; ++k) {
                Vec3 a = q, b = q;
                a[k] += 2 * h;
                b[k] -= 2 * h;
                Real fa = e.value(a), fb = e.value(b);
                fmax = std::max({fmax, std::fabs(fa), std::fabs(fb)});
                c2[k] = (fa - fb) / (a[k] - b[k]);
            }
            Real rounding = 8 * std::numeric_limits<Real>::epsilon() * (fmax + 1) / h;
            INFO("seed " << seed << " point " << q.transpose() << " analytic " << g.transpose()
                         << " central " << c.transpose() << " central 2h " << c2.transpose());
            REQUIRE((g - c).norm() <= 2 * (c2 - c).norm() + rounding);
            ++compared;
        }
    }
    CHECK(compared > 5000);
}

TEST_CASE("instancing stores a shared subtree once", "[program][instancing]") {
    // A forest: 61 unique models of 20 primitives each, instanced 4000 times.
    RandomTrees r(42);
    std::vector<Tree> models;
    for (int m = 0; m < 61; ++m) {
        std::vector<Tree> parts;
        for (int i = 0; i < 20; ++i)
            parts.push_back(segment(r.vec(0.3), r.vec(0.3) + Vec3(0, 1, 0), 0.2, 1, KernelSpec::poly(3)));
        models.push_back(sum(parts));
    }
    std::vector<Tree> forest;
    for (int i = 0; i < 4000; ++i)
        forest.push_back(models[std::size_t(i % 61)]
                             .rotated(Vec3::UnitY(), r.uniform(0, 360))
                             .translated(Vec3(r.uniform(-50, 50), 0, r.uniform(-50, 50))));
    Tree scene = sum(forest);
    Program p = compile(scene);
    ProgramStats s = p.stats();
    CHECK(s.primitives == 61 * 20);
    CHECK(s.instances == 4000);
    CHECK(s.tapes == 62);
    // And it evaluates like the expanded tree.
    ReferenceEvaluator ref(scene);
    Evaluator e(p);
    for (int i = 0; i < 200; ++i) {
        Vec3 q(r.uniform(-50, 50), r.uniform(-0.5, 1.5), r.uniform(-50, 50));
        REQUIRE(close(e.value(q), ref.value(q), 1 + std::fabs(ref.value(q))));
    }
}

TEST_CASE("central-difference steps scale with the scene", "[program][gradient]") {
    // The same scene at scales 1e-6, 1 and 1e6: the relative gradient error stays small.
    for (Real scale : {1e-6, 1.0, 1e6}) {
        Tree t = sum({point(Vec3::Zero(), 1), segment(Vec3(0.5, 0, 0), Vec3(1, 1, 0), 0.7, 0.8)})
                     .scaled(scale);
        Program p = compile(t);
        Evaluator e(p);
        for (Vec3 q : {Vec3(0.3, 0.2, 0.1), Vec3(0.7, 0.4, -0.2), Vec3(0.1, -0.4, 0.3)}) {
            q *= scale;
            Vec3 g;
            e.valueAndGradient(q, g);
            Vec3 c = e.centralGradient(q);
            Real angle = std::atan2(g.cross(c).norm(), g.dot(c));
            INFO("scale " << scale);
            CHECK(angle < 1e-8);
        }
    }
}

namespace {

/// Clauses a compacted tape keeps in the opcode test below: the result's clause and the
/// clauses its register operands need (r0, r1 and r2 = r0 + r1 for a; r3 for b).
std::size_t liveClauses(detail::Op op) {
    using detail::Op;
    switch (op) {
        case Op::Const:
        case Op::Prims:
        case Op::Instances:
        case Op::Call:
        case Op::Implicit:
        case Op::Particles:
            return 1;
        case Op::Add:
        case Op::Max:
        case Op::Min:
        case Op::Diff:
            return 5;
        case Op::Reflect:
        case Op::Copy:
            return 4;
    }
    return 0;
}

}  // namespace

TEST_CASE("compaction keeps the clauses the opcode table's register operands read",
          "[program][specialize]") {
    using namespace blobtree::detail;
    // A root tape with a primitive group, an instance group, an implicit leaf and a particle
    // set to borrow.
    Tree shared = sum({point(Vec3(0, 0, 0), 1), point(Vec3(0.5, 0, 0), 0.8)});
    Tree scene =
        sum({shared.translated(Vec3(0.3, 0, 0)), shared.translated(Vec3(-0.3, 0.2, 0)),
             point(Vec3(0, 0.4, 0), 0.8), implicit(ImplicitShape::sphere(Vec3(0.1, 0, 0.2), 0.6)),
             particles({Vec3(0.2, 0.1, 0), Vec3(-0.1, 0.3, 0.1)}, 0.7)});
    FieldParams fp;
    fp.iso = 0.4;
    Program src = compile(scene, fp);
    const ProgramData& sd = src.data();
    const Tape& st = *sd.tapes[0];
    REQUIRE(!st.prims.empty());
    REQUIRE(!st.instGroups.empty());
    REQUIRE(!st.implicits.empty());
    REQUIRE(!st.particles.empty());
    REQUIRE(!sd.instances->empty());
    auto programOf = [&](const Tape& t) {
        auto d = std::make_shared<ProgramData>(sd);
        d->tapes[0] = std::make_shared<const Tape>(t);
        return Program(d);
    };
    RandomTrees r(5);
    for (std::size_t k = 0; k < kOpCount; ++k) {
        const OpInfo& info = kOps[k];
        INFO("op " << info.name);
        Tape t;
        t.frames = st.frames;
        t.prims = st.prims;
        t.instGroups = st.instGroups;
        t.implicits = st.implicits;
        t.particles = st.particles;
        t.constants = {0.375};
        t.support = st.support;
        // Operand a reads r2 if a register, b reads r3; index operands name entry 0.
        auto operand = [](Operand role, std::uint32_t reg) {
            return role == Operand::Register ? reg : 0;
        };
        t.clauses = {{Op::Prims, 0, 0, 0},
                     {Op::Implicit, 1, 0, 0},
                     {Op::Add, 2, 0, 1},
                     {Op::Instances, 3, 0, 0},
                     {Op::Call, 4, 0, 0},
                     {Op::Const, 5, 0, 0},
                     {info.op, 6, operand(info.a, 2), operand(info.b, 3)},
                     {Op::Max, 7, 4, 5}};  // dead
        t.registers = 8;
        t.result = 6;
        Tape c = t;
        compactTape(c);
        CHECK(c.clauses.size() == liveClauses(info.op));
        CHECK(c.registers <= t.registers);
        for (const Clause& cl : c.clauses) {
            CHECK(cl.out < c.registers);
            if (readsA(cl.op)) CHECK(cl.a < c.registers);
            if (readsB(cl.op)) CHECK(cl.b < c.registers);
        }
        // The result's clause is last; its index operands are kept as they were.
        const Clause& last = c.clauses.back();
        CHECK(last.op == info.op);
        CHECK(last.out == c.result);
        if (!readsA(info.op)) CHECK(last.a == t.clauses[6].a);
        if (!readsB(info.op)) CHECK(last.b == t.clauses[6].b);
        // The same operations on renumbered registers: bitwise the same results.
        Program full = programOf(t), compact = programOf(c);
        Evaluator ef(full), ec(compact);
        std::vector<Vec3> pts;
        for (int i = 0; i < 40; ++i) pts.push_back(r.vec(1.5));
        std::vector<Real> bf(pts.size()), bc(pts.size());
        ef.values(pts.data(), pts.size(), bf.data());
        ec.values(pts.data(), pts.size(), bc.data());
        for (std::size_t i = 0; i < pts.size(); ++i) {
            Vec3 gf, gc;
            REQUIRE(ef.valueAndGradient(pts[i], gf) == ec.valueAndGradient(pts[i], gc));
            REQUIRE(gf == gc);
            REQUIRE(bf[i] == bc[i]);
        }
        for (int b = 0; b < 10; ++b) {
            AABB box = sampleBox(r);
            Interval i1 = ef.bound(box), i2 = ec.bound(box);
            REQUIRE(i1.lo == i2.lo);
            REQUIRE(i1.hi == i2.hi);
            REQUIRE(ef.lipschitz(box) == ec.lipschitz(box));
        }
    }
}
