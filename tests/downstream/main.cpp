// Builds a two-point blob through the installed library and checks one field value.
#include <blobtree/tree/program.h>

#include <cmath>
#include <cstdio>

int main() {
    using namespace blobtree;
    Tree t = point(Vec3(0, 0, 0), 1) + point(Vec3(1, 0, 0), 1);
    Evaluator e(compile(t));
    // Wyvill kernel at a = 0.5 is exactly 0.5; the midpoint is at a = 0.5 from both points.
    double v = e.value(Vec3(0.5, 0, 0));
    if (std::fabs(v - 1.0) > 1e-12) {
        std::printf("downstream: unexpected field value %.17g\n", v);
        return 1;
    }
    std::printf("downstream: find_package(blobtree) works, f = %.17g\n", v);
    return 0;
}
