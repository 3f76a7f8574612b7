// Builds a two-point blob through the installed library and checks one field value.
#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/raymarch/blob_intersector.h>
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
    // The ray and meshing modules link too.
    BlobIntersector rays(compile(t));
    BlobHit hit;
    if (!rays.closestHit(Ray(Vec3(0.5, 0, 5), Vec3(0, 0, -1)), 0, kInfinity, hit)) {
        std::printf("downstream: the ray missed\n");
        return 1;
    }
    MarchingCubesOptions mc;
    mc.grid.resolution = 16;
    IndexedMesh mesh = marchingCubes(compile(t), mc);
    std::printf("downstream: find_package(blobtree) works, f = %.17g, hit at t = %.6g, %zu triangles\n",
                v, hit.t, mesh.triangles.size());
    return 0;
}
