#pragma once
// What the tests of mesh files share: a marching cubes mesh of the torus scene, and values
// rounded to float as binary PLY and STL (and OpenMesh's readers) store them.

#include <blobtree/polygonize/marching_cubes.h>

#include <vector>

#include "scenes.h"

namespace blobtree::testing {

/// The torus scene meshed at a quarter of its feature size.
inline IndexedMesh torusMesh() {
    Scene s = torusScene();
    Program p = s.compile();
    MarchingCubesOptions o;
    o.grid.voxelSize = s.feature / 4;
    return marchingCubes(p, o);
}

/// @p x rounded to float. Through a volatile: GCC 12's SLP vectorizer (-O2 and -O3) drops the
/// double -> float -> double round trip of the coordinates in
/// Vec3(double(float(v.x())), double(float(v.y())), double(float(v.z()))) inside a loop.
inline Real toFloat(Real x) {
    volatile float f = static_cast<float>(x);
    return f;
}

inline Vec3 toFloat(const Vec3& v) { return Vec3(toFloat(v.x()), toFloat(v.y()), toFloat(v.z())); }

inline std::vector<Vec3> toFloat(const std::vector<Vec3>& v) {
    std::vector<Vec3> out;
    for (const Vec3& p : v) out.push_back(toFloat(p));
    return out;
}

}  // namespace blobtree::testing
