// Field evaluation throughput: plain recursive tree against the compiled program, and against
// compiled + BVH + programs specialised to 8^3 blocks, for N point primitives at a fixed local
// density (about 20 supports overlap at any point of the occupied region).
//
// Usage: bench_eval [--quick]
// Prints a Markdown table: points per second, ratio to the plain tree, and the largest
// difference of each method's values from the plain tree's.

#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

using namespace blobtree;

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

struct Blocks {
    std::vector<AABB> boxes;
    std::vector<Vec3> points;  // 512 per block, block after block
};

/// Random 8^3 blocks of grid points (spacing h) inside the cube [0, L]^3.
Blocks makeBlocks(std::mt19937_64& rng, Real L, Real h, int count) {
    Blocks b;
    std::uniform_real_distribution<Real> u(0, L - 8 * h);
    for (int k = 0; k < count; ++k) {
        Vec3 o(u(rng), u(rng), u(rng));
        b.boxes.emplace_back(o, o + Vec3::Constant(7 * h));
        for (int z = 0; z < 8; ++z)
            for (int y = 0; y < 8; ++y)
                for (int x = 0; x < 8; ++x) b.points.push_back(o + h * Vec3(x, y, z));
    }
    return b;
}

struct Row {
    const char* method;
    double rate;
    double maxError;
};

}  // namespace

int main(int argc, char** argv) {
    bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
    std::printf("# Field evaluation, points per second (one thread)\n\n");
    std::printf("compiler and flags: %s\n\n", BLOBTREE_BENCH_FLAGS);
    std::printf("| N | method | points/s | vs plain tree | max abs difference from the plain tree | "
                "cost per point vs N = 1000 |\n|---|---|---|---|---|---|\n");
    const Real R = 1;
    const Real density = 20 / (4.0 / 3.0 * kPi * R * R * R);  // supports overlapping a point
    double fastestAt1000 = 0;
    for (int N : {10, 1000, 100000}) {
        std::mt19937_64 rng(12345);
        Real L = std::cbrt(N / density);
        L = std::max(L, Real(2.5));  // N = 10: the cube still holds an 8^3 block
        std::uniform_real_distribution<Real> u(0, L);
        std::vector<Tree> prims;
        for (int i = 0; i < N; ++i)
            prims.push_back(point(Vec3(u(rng), u(rng), u(rng)), R, 1, KernelSpec::wyvill()));
        Tree tree = sum(prims);
        FieldParams fp;
        Program program = compile(tree, fp);
        ReferenceEvaluator plain(tree, fp);
        Evaluator eval(program);

        int nBlocks = quick ? 20 : 200;
        Blocks blocks = makeBlocks(rng, L, R / 4, nBlocks);
        std::size_t n = blocks.points.size();
        // The plain tree visits all N primitives per point: evaluate a subset.
        std::size_t nPlain = std::min<std::size_t>(n, std::max<std::size_t>(512, 4e7 / N));
        if (quick) nPlain = std::min<std::size_t>(nPlain, 2048);

        std::vector<Real> ref(nPlain), out(n);
        auto t0 = Clock::now();
        for (std::size_t i = 0; i < nPlain; ++i) ref[i] = plain.value(blocks.points[i]);
        auto t1 = Clock::now();
        double plainRate = nPlain / seconds(t0, t1);

        auto maxErr = [&](const std::vector<Real>& v) {
            double m = 0;
            for (std::size_t i = 0; i < nPlain; ++i) m = std::max(m, std::fabs(v[i] - ref[i]));
            return m;
        };

        std::vector<Row> rows;
        rows.push_back({"plain recursive tree", plainRate, 0});

        // Compiled program without its BVH: compile with groups too large for one, one point at
        // a time (the tape alone).
        {
            CompileOptions flat;
            flat.bvhLeafSize = 1 << 30;
            Program p2 = compile(tree, fp, flat);
            Evaluator e2(p2);
            std::size_t m = nPlain;
            auto a = Clock::now();
            for (std::size_t i = 0; i < m; ++i) out[i] = e2.value(blocks.points[i]);
            auto b = Clock::now();
            rows.push_back({"compiled tape, one point at a time (no BVH)", m / seconds(a, b), maxErr(out)});
        }
        {
            auto a = Clock::now();
            for (std::size_t i = 0; i < n; ++i) out[i] = eval.value(blocks.points[i]);
            auto b = Clock::now();
            rows.push_back({"compiled + BVH, one point at a time", n / seconds(a, b), maxErr(out)});
        }
        {
            auto a = Clock::now();
            eval.values(blocks.points.data(), n, out.data());
            auto b = Clock::now();
            rows.push_back({"compiled + BVH, batches", n / seconds(a, b), maxErr(out)});
        }
        {
            auto a = Clock::now();
            for (std::size_t k = 0; k < blocks.boxes.size(); ++k)
                eval.valuesInBox(blocks.boxes[k], blocks.points.data() + 512 * k, 512,
                                 out.data() + 512 * k);
            auto b = Clock::now();
            rows.push_back({"compiled + BVH + specialised 8^3 batches", n / seconds(a, b), maxErr(out)});
        }
        double fastest = 0;
        for (const Row& r : rows) fastest = std::max(fastest, r.rate);
        if (N == 1000) fastestAt1000 = fastest;
        for (const Row& r : rows) {
            char costRatio[32] = "";
            if (r.rate == fastest && fastestAt1000 > 0)
                std::snprintf(costRatio, sizeof costRatio, "%.2f", fastestAt1000 / r.rate);
            std::printf("| %d | %s | %.3g | %.1fx | %.2g | %s |\n", N, r.method, r.rate,
                        r.rate / plainRate, r.maxError, costRatio);
        }
    }
    std::printf("\nPoints: 8^3 grid blocks (spacing R/4) at random places in the occupied cube; "
                "the plain tree evaluates a prefix of the same points.\n");
    return 0;
}
