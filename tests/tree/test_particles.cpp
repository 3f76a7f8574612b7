// Particle sets: the compiled set against the same particles as point nodes and against brute
// force, bounds over boxes, specialisation, SPH weights against O(N^2) sums in long double, and
// the builder's refusals.

#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#include <catch2/catch.hpp>

#include "support/random.h"

using namespace blobtree;
namespace bt = blobtree::testing;

namespace {

struct Cloud {
    std::vector<Vec3> pos;
    std::vector<Real> radius, strength;
};

Cloud randomCloud(bt::Rng& rng, std::size_t n, Real side, bool perRadius, bool perStrength,
                  bool negative) {
    Cloud c;
    for (std::size_t i = 0; i < n; ++i) {
        c.pos.push_back(bt::drawVec([&](int) { return bt::uniform(rng, -side, side); }));
        if (perRadius) c.radius.push_back(bt::uniform(rng, 0.05, 0.4));
        if (perStrength) {
            Real s = bt::uniform(rng, 0.2, 1.5);
            if (negative && bt::uniform01(rng) < 0.2) s = -s;
            c.strength.push_back(s);
        }
    }
    return c;
}

Tree asParticles(const Cloud& c, Real radius, const KernelSpec& k,
                 ParticleWeights w = ParticleWeights::None) {
    ParticleInput in;
    in.positions = std::make_shared<const std::vector<Vec3>>(c.pos);
    if (!c.radius.empty()) in.radii = std::make_shared<const std::vector<Real>>(c.radius);
    if (!c.strength.empty()) in.strengths = std::make_shared<const std::vector<Real>>(c.strength);
    in.radius = radius;
    in.kernel = k;
    in.weights = w;
    return particles(std::move(in));
}

Tree asPoints(const Cloud& c, Real radius, const KernelSpec& k) {
    std::vector<Tree> kids;
    for (std::size_t i = 0; i < c.pos.size(); ++i)
        kids.push_back(point(c.pos[i], c.radius.empty() ? radius : c.radius[i],
                             c.strength.empty() ? 1 : c.strength[i], k));
    return sum(std::move(kids));
}

/// |f| summed over the particles at p: the scale of the rounding of a sum in another order.
Real magnitude(const Cloud& c, Real radius, const KernelSpec& k, const Vec3& p) {
    Real m = 0;
    for (std::size_t i = 0; i < c.pos.size(); ++i) {
        Primitive prim{PointSkeleton{c.pos[i]}, c.radius.empty() ? radius : c.radius[i],
                       c.strength.empty() ? 1 : c.strength[i], k};
        m += std::fabs(primitiveField(prim, p, FieldParams{}.threshold(), nullptr));
    }
    return m;
}

}  // namespace

TEST_CASE("a particle set has the field of the same particles as point nodes",
          "[particles]") {
    const KernelSpec kernels[] = {KernelSpec::wyvill(), KernelSpec::poly(2), KernelSpec::poly(3),
                                  KernelSpec::metaball(), KernelSpec::blinn(3)};
    int checked = 0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed) {
        bt::Rng rng(seed);
        const KernelSpec& k = kernels[seed % 5];
        bool perRadius = k.compact() && seed % 3 == 0, perStrength = k.compact() && seed % 2 == 0;
        std::size_t n = std::size_t(bt::uniformInt(rng, 1, 600));
        Cloud c = randomCloud(rng, n, 1.0, perRadius, perStrength, true);
        Real radius = bt::uniform(rng, 0.1, 0.5);
        Tree set = asParticles(c, radius, k);
        Tree pts = asPoints(c, radius, k);
        Program ps = compile(set), pp = compile(pts);
        Evaluator es(ps), ep(pp);
        ReferenceEvaluator ref(set);
        CHECK(ps.support().contains(pp.support().lo));
        CHECK(ps.support().contains(pp.support().hi));
        for (int i = 0; i < 200; ++i) {
            Vec3 p = bt::drawVec([&](int) { return bt::uniform(rng, -1.5, 1.5); });
            if (i % 4 == 0) p = c.pos[std::size_t(i) % n] + Vec3(1e-3, 0, 0);  // near a centre
            Vec3 gs, gp, gr;
            Real vs = es.valueAndGradient(p, gs), vp = ep.valueAndGradient(p, gp);
            Real vr = ref.valueAndGradient(p, gr);
            Real mag = magnitude(c, radius, k, p);
            Real tol = 1e-13 * (1 + mag);
            INFO("seed " << seed << " kernel " << kernelName(k.type) << " n " << n << " p "
                         << p.transpose());
            REQUIRE(std::fabs(vs - vp) <= tol);
            REQUIRE(std::fabs(vs - vr) <= tol);
            REQUIRE(es.value(p) == vs);
            // Gradients: sums of the same terms in another order
            REQUIRE((gs - gp).norm() <= 1e-11 * (1 + gp.norm() + mag / radius));
            REQUIRE((gs - gr).norm() <= 1e-11 * (1 + gr.norm() + mag / radius));
            ++checked;
        }
    }
    CHECK(checked == 8000);
}

TEST_CASE("particle set bounds over boxes contain the field", "[particles]") {
    int boxes = 0;
    for (std::uint64_t seed = 1; seed <= 12; ++seed) {
        bt::Rng rng(100 + seed);
        // Big boxes take the whole-set bound (more than 512 candidates), small ones the sum
        std::size_t n = seed % 4 == 0 ? 70000 : std::size_t(bt::uniformInt(rng, 50, 3000));
        Cloud c = randomCloud(rng, n, 1.0, seed % 2 == 0, seed % 3 == 0, seed % 5 == 0);
        Tree set = asParticles(c, 0.15, KernelSpec::poly(3));
        Program prog = compile(set);
        Evaluator e(prog);
        for (int b = 0; b < 30; ++b) {
            Vec3 lo = bt::drawVec([&](int) { return bt::uniform(rng, -1.3, 1.0); });
            Real side = b % 10 == 0 ? 2.5 : bt::uniform(rng, 0.01, 0.5);
            AABB box(lo, lo + Vec3::Constant(side));
            Interval I = e.bound(box);
            Real L = e.lipschitz(box);
            for (int i = 0; i < 40; ++i) {
                Vec3 p = bt::drawVec(
                    [&](int a) { return bt::uniform(rng, box.lo[a], box.hi[a]); });
                Vec3 q = bt::drawVec(
                    [&](int a) { return bt::uniform(rng, box.lo[a], box.hi[a]); });
                Real vp = e.value(p), vq = e.value(q);
                INFO("seed " << seed << " box " << b << " point " << i);
                REQUIRE(vp >= I.lo);
                REQUIRE(vp <= I.hi);
                REQUIRE(std::fabs(vp - vq) <= L * (p - q).norm() * (1 + 1e-9) + 1e-14);
            }
            ++boxes;
        }
    }
    CHECK(boxes == 360);
}

TEST_CASE("a particle set specialised to a box keeps its field there", "[particles]") {
    bt::Rng rng(7);
    Cloud c = randomCloud(rng, 20000, 1.0, true, true, false);
    Tree set = asParticles(c, 0.1, KernelSpec::wyvill());
    Program prog = compile(set);
    Evaluator e(prog);
    for (int b = 0; b < 20; ++b) {
        Vec3 lo = bt::drawVec([&](int) { return bt::uniform(rng, -1.1, 0.9); });
        AABB box(lo, lo + Vec3::Constant(bt::uniform(rng, 0.02, 0.3)));
        Program sp = specialize(prog, box);
        Evaluator es(sp);
        std::vector<Vec3> pts;
        for (int i = 0; i < 100; ++i)
            pts.push_back(bt::drawVec([&](int a) { return bt::uniform(rng, box.lo[a], box.hi[a]); }));
        std::vector<Real> batch(pts.size());
        es.values(pts.data(), pts.size(), batch.data());
        for (std::size_t i = 0; i < pts.size(); ++i) {
            Real v = e.value(pts[i]);
            Real mag = magnitude(c, 0.1, KernelSpec::wyvill(), pts[i]);
            INFO("box " << b << " point " << i);
            REQUIRE(std::fabs(es.value(pts[i]) - v) <= 1e-13 * (1 + mag));
            REQUIRE(std::fabs(batch[i] - v) <= 1e-13 * (1 + mag));
        }
    }
}

TEST_CASE("SPH weights divide each strength by the density at its particle", "[particles]") {
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
        bt::Rng rng(200 + seed);
        // A jittered lattice of spacing 2r, support R = 4r (smoothing length 2r)
        const Real r = 0.05, R = 4 * r;
        Cloud c;
        for (int x = 0; x < 8; ++x)
            for (int y = 0; y < 8; ++y)
                for (int z = 0; z < 6; ++z) {
                    Vec3 jitter = bt::drawVec([&](int) { return bt::uniform(rng, -0.3, 0.3) * r; });
                    c.pos.push_back(Vec3(2 * r * x, 2 * r * y, 2 * r * z) + jitter);
                    if (seed % 2 == 0) c.strength.push_back(bt::uniform(rng, 0.5, 2.0));
                    if (seed % 3 == 0) c.radius.push_back(R * bt::uniform(rng, 0.8, 1.2));
                }
        const KernelSpec k = seed <= 3 ? KernelSpec::poly(3) : KernelSpec::wyvill();
        Tree set = asParticles(c, R, k, ParticleWeights::Sph);
        const ParticleSet& ps = set.node().particles();
        REQUIRE(ps.weighted);
        const std::size_t n = c.pos.size();
        Kernel kernel = Kernel::resolve(k, 1, FieldParams{}.threshold());
        Real worst = 0;
        for (std::size_t j = 0; j < n; ++j) {
            long double rho = 0;
            for (std::size_t i = 0; i < n; ++i) {
                long double Ri = c.radius.empty() ? R : c.radius[i];
                long double d = std::sqrt((long double)(c.pos[j] - c.pos[i]).squaredNorm());
                long double a = d / Ri;
                if (a >= 1) continue;
                long double u = a * a;
                // (1 - u)^3, or the soft-object polynomial, in long double
                rho += k.type == KernelType::Poly
                           ? (1 - u) * (1 - u) * (1 - u)
                           : 1 - 22.0L / 9 * u + 17.0L / 9 * u * u - 4.0L / 9 * u * u * u;
            }
            long double s = c.strength.empty() ? 1 : c.strength[j];
            long double want = s / rho;
            worst = std::max(worst, Real(std::fabs((long double)(*ps.weighted)[j] - want) / want));
        }
        (void)kernel;
        INFO("seed " << seed);
        CHECK(worst <= 1e-13);
    }
}

TEST_CASE("SPH weights make the level set of a filled lattice about 1 inside", "[particles]") {
    // Far from the boundary of a regular lattice every particle has the same density, so the
    // weighted field is sum_j K(x - x_j) / rho = 1 at each particle (Shepard normalisation).
    const Real r = 0.05, R = 4 * r;
    std::vector<Vec3> pos;
    for (int x = 0; x < 16; ++x)
        for (int y = 0; y < 16; ++y)
            for (int z = 0; z < 16; ++z) pos.push_back(Vec3(2 * r * x, 2 * r * y, 2 * r * z));
    Tree set = particles(pos, R, 1, KernelSpec::poly(3), ParticleWeights::Sph);
    Program prog = compile(set);
    Evaluator e(prog);
    Vec3 centre(2 * r * 8, 2 * r * 8, 2 * r * 8);
    CHECK(e.value(centre) == Approx(1).epsilon(1e-12));
    // Outside the lattice, at a face, the field falls to about a half
    Vec3 face(2 * r * 8, 2 * r * 8, -r);
    Real f = e.value(face);
    CHECK(f > 0.2);
    CHECK(f < 0.8);
}

TEST_CASE("particle sets under transforms and shared by several parents", "[particles]") {
    bt::Rng rng(11);
    Cloud c = randomCloud(rng, 3000, 0.5, false, true, false);
    Tree set = asParticles(c, 0.12, KernelSpec::poly(2));
    Tree scene = sum({set.rotated(Vec3(1, 2, 3), 40).translated(Vec3(0.7, 0, 0)),
                      set.scaled(Vec3(1, 0.5, 2)).translated(Vec3(-0.6, 0.2, 0)), set});
    CompileOptions opt;
    opt.minInstancePrimitives = 1;  // the shared set becomes a sub-program
    for (int mode = 0; mode < 2; ++mode) {
        Program prog = mode == 0 ? compile(scene) : compile(scene, FieldParams{}, opt);
        Evaluator e(prog);
        ReferenceEvaluator ref(scene);
        for (int i = 0; i < 400; ++i) {
            Vec3 p = bt::drawVec([&](int) { return bt::uniform(rng, -1.3, 1.3); });
            Vec3 g, gr;
            Real v = e.valueAndGradient(p, g), vr = ref.valueAndGradient(p, gr);
            INFO("mode " << mode << " point " << i);
            REQUIRE(std::fabs(v - vr) <= 1e-12 * (1 + std::fabs(vr)) * 40);
            REQUIRE((g - gr).norm() <= 1e-10 * (1 + gr.norm()) * 40);
        }
        Interval I = e.bound(AABB(Vec3::Constant(-0.2), Vec3::Constant(0.1)));
        Real v = e.value(Vec3::Constant(-0.05));
        CHECK(v >= I.lo);
        CHECK(v <= I.hi);
    }
}

TEST_CASE("particle sets of degenerate shapes", "[particles]") {
    // Empty, single, coincident, and one far outlier (the grid's cells grow to fit 2^20 of
    // them along the bounds; the field stays exact).
    Tree empty = particles(std::vector<Vec3>{}, 0.5);
    CHECK(Evaluator(compile(empty)).value(Vec3::Zero()) == 0);
    Tree one = particles({Vec3(1, 2, 3)}, 0.5, 2.0, KernelSpec::poly(3));
    CHECK(Evaluator(compile(one)).value(Vec3(1, 2, 3.25)) ==
          Approx(2.0 * std::pow(1 - 0.25, 3)).epsilon(1e-15));
    std::vector<Vec3> same(1000, Vec3(0.5, 0.5, 0.5));
    Tree stack = particles(same, 0.5, 1, KernelSpec::poly(3));
    CHECK(Evaluator(compile(stack)).value(Vec3(0.5, 0.5, 0.75)) ==
          Approx(1000 * std::pow(1 - 0.25, 3)).epsilon(1e-12));
    std::vector<Vec3> far = {Vec3(0, 0, 0), Vec3(0.1, 0, 0), Vec3(1e9, 0, 0)};
    Tree outlier = particles(far, 0.2, 1, KernelSpec::poly(3));
    Evaluator e(compile(outlier));
    CHECK(e.value(Vec3(0.05, 0, 0)) == Approx(2 * std::pow(1 - 0.0625, 3)).epsilon(1e-14));
    CHECK(e.value(Vec3(1e9, 0, 0.1)) == Approx(std::pow(1 - 0.25, 3)).epsilon(1e-9));
    TreeInfo info = describe(sum({stack, outlier.translated(Vec3(1, 0, 0)), stack}));
    CHECK(info.particles == 2003);
}

TEST_CASE("the particle builder refuses bad arrays naming the entry", "[particles]") {
    auto refuses = [](ParticleInput in, const std::string& field) {
        try {
            particles(std::move(in));
        } catch (const InvalidArgument& e) {
            INFO(e.what());
            CHECK(e.field() == field);
            return;
        }
        FAIL("accepted; expected a refusal naming " << field);
    };
    auto with = [](std::vector<Vec3> p) {
        ParticleInput in;
        in.positions = std::make_shared<const std::vector<Vec3>>(std::move(p));
        return in;
    };
    const Real nan = std::numeric_limits<Real>::quiet_NaN();
    std::vector<Vec3> ok(20000, Vec3(0, 0, 0));
    std::vector<Vec3> bad = ok;
    bad[12345] = Vec3(0, nan, 0);
    refuses(with(bad), "positions[12345]");
    ParticleInput r = with(ok);
    std::vector<Real> radii(20000, 0.5);
    radii[17] = -1;
    radii[19000] = 0;
    r.radii = std::make_shared<const std::vector<Real>>(radii);
    refuses(r, "radius[17]");
    ParticleInput s = with(ok);
    std::vector<Real> str(20000, 1.0);
    str[9999] = 0;
    s.strengths = std::make_shared<const std::vector<Real>>(str);
    refuses(s, "strength[9999]");
    ParticleInput m = with(ok);
    m.strengths = std::make_shared<const std::vector<Real>>(std::vector<Real>(3, 1.0));
    refuses(m, "strength");
    ParticleInput u = with(ok);
    u.radius = -2;
    refuses(u, "radius");
    ParticleInput b = with(ok);
    b.kernel = KernelSpec::blinn(2);
    b.weights = ParticleWeights::Sph;
    refuses(b, "kernel");
    ParticleInput k = with(ok);
    k.kernel = KernelSpec::poly(40);
    refuses(k, "exponent");
}

TEST_CASE("lattice values equal point values", "[particles][program]") {
    // Splatted (sums of point members and particle sets) or batched (anything else): the same
    // field at the lattice points origin + h (base + (i, j, k)) up to the order of the sums.
    bt::Rng rng(23);
    Cloud c = randomCloud(rng, 4000, 0.8, true, true, true);
    std::vector<Tree> kids;
    for (int i = 0; i < 30; ++i)
        kids.push_back(point(bt::drawVec([&](int) { return bt::uniform(rng, -1, 1); }),
                             bt::uniform(rng, 0.1, 0.5), bt::uniform(rng, -1, 2) + 0.01,
                             i % 2 ? KernelSpec::poly(2) : KernelSpec::metaball()));
    Tree blobs = sum(kids);
    Tree set = asParticles(c, 0.2, KernelSpec::wyvill());
    const Tree scenes[] = {set, sum({set, blobs}), blobs,
                           max({set, segment(Vec3(0, 0, 0), Vec3(1, 0, 0), 0.3)}),
                           set.translated(Vec3(0.1, 0, 0)),
                           difference(blobs, implicit(ImplicitShape::sphere(Vec3::Zero(), 0.5)))};
    for (int s = 0; s < 6; ++s) {
        Program prog = compile(scenes[s]);
        Evaluator e(prog);
        for (int b = 0; b < 12; ++b) {
            const Real h = bt::uniform(rng, 0.01, 0.08);
            const Vec3 origin = bt::drawVec([&](int) { return bt::uniform(rng, -0.1, 0.1); });
            const std::int32_t base[3] = {bt::uniformInt(rng, -40, 20), bt::uniformInt(rng, -40, 20),
                                          bt::uniformInt(rng, -40, 20)};
            const int n = b % 3 == 0 ? 5 : 8;
            std::vector<Real> out(std::size_t(n * n * n));
            e.latticeValues(origin, h, base, n, out.data());
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j)
                    for (int k = 0; k < n; ++k) {
                        Vec3 p = origin + h * Vec3(Real(base[0] + i), Real(base[1] + j),
                                                   Real(base[2] + k));
                        Real v = e.value(p);
                        Real got = out[std::size_t((i * n + j) * n + k)];
                        INFO("scene " << s << " lattice " << b << " point " << i << " " << j
                                      << " " << k);
                        REQUIRE(std::fabs(got - v) <= 1e-12 * (1 + std::fabs(v) + 30));
                    }
        }
    }
}
