#pragma once
/// @file example_common.h
/// The summary the example programs print: node counts, bounds of the solid and a few field
/// values, then the scene written to the path given on the command line.

#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>

#include <cstdio>
#include <exception>
#include <initializer_list>
#include <string>

namespace blobtree::examples {

inline void printSummary(const char* title, const Scene& scene,
                         std::initializer_list<Vec3> probes) {
    TreeInfo info = describe(scene.root);
    Program program = compile(scene.root, scene.params);
    std::printf("%s\n", title);
    std::printf("  nodes: %llu unique, %llu expanded, %llu shared; depth %llu\n",
                static_cast<unsigned long long>(info.uniqueNodes),
                static_cast<unsigned long long>(info.expandedNodes),
                static_cast<unsigned long long>(info.sharedNodes),
                static_cast<unsigned long long>(info.depth));
    std::printf("  kinds:");
    for (const auto& c : info.counts) {
        std::printf(" %s %llu", c.first.c_str(), static_cast<unsigned long long>(c.second));
    }
    std::printf("\n");
    const AABB& b = program.bounds();
    std::printf("  bounds of the solid: [%.3f, %.3f] x [%.3f, %.3f] x [%.3f, %.3f]\n", b.lo.x(),
                b.hi.x(), b.lo.y(), b.hi.y(), b.lo.z(), b.hi.z());
    Evaluator ev(program);
    for (const Vec3& p : probes) {
        Vec3 g;
        Real f = ev.valueAndGradient(p, g);
        std::printf("  f(%.2f, %.2f, %.2f) = %.6f (%s), |grad f| = %.4f\n", p.x(), p.y(), p.z(), f,
                    f > scene.params.iso ? "inside" : "outside", g.norm());
    }
}

/// Prints the summary and writes the scene to argv[1] if given. @return the exit status.
template <typename Build>
int runExample(int argc, char** argv, const char* title, Build build,
               std::initializer_list<Vec3> probes) {
    try {
        Scene scene = build();
        printSummary(title, scene, probes);
        if (argc > 1) {
            saveScene(scene, argv[1]);
            std::printf("  wrote %s\n", argv[1]);
        }
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
        return 1;
    }
}

}  // namespace blobtree::examples
