#pragma once
// Test scenes with closed-form isosurfaces, and their exact volumes and topology.
//
// A skeletal primitive s K(d / R) with the kernel (1 - a^2)^k has the isosurface d = r at
// r = R sqrt(1 - (iso / s)^(1 / k)): a sphere about a point, a torus about a circle, the offset
// surface of a box. The references are computed from these formulas, not from the meshers.

#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#include <cmath>
#include <filesystem>
#include <string>

namespace blobtree::testing {

constexpr Real kIso = 0.5;

/// Isosurface distance from the skeleton of s (1 - (d/R)^2)^k = iso.
inline Real isoDistance(Real R, Real s, int k, Real iso = kIso) {
    return R * std::sqrt(1 - std::pow(iso / s, 1.0 / k));
}

struct Scene {
    Tree tree;
    Real volume = 0;       ///< exact volume of the solid
    long long euler = 2;   ///< Euler characteristic of its surface
    Real feature = 1;      ///< smallest feature size (for choosing voxel sizes)
    Program compile() const {
        FieldParams fp;
        fp.iso = kIso;
        return blobtree::compile(tree, fp);
    }
};

/// Default centre of sphereScene, off the grid origin.
inline const Vec3 kSphereCentre(0.013, -0.021, 0.007);

/// A point blob: a sphere of radius r.
inline Scene sphereScene(const Vec3& c = kSphereCentre, Real R = 1, int k = 2) {
    Scene s;
    s.tree = point(c, R, 1, KernelSpec::poly(k));
    Real r = isoDistance(R, 1, k);
    s.volume = 4.0 / 3.0 * kPi * r * r * r;
    s.euler = 2;
    s.feature = r;
    return s;
}

/// A circle skeleton: a torus with major radius C and tube radius r (genus 1).
inline Scene torusScene(Real C = 1, Real R = 0.5, int k = 2) {
    Scene s;
    Vec3 n = Vec3(0.2, 0.1, 1).normalized();
    s.tree = circle(Vec3(0.011, 0.017, -0.009), n, C, R, 1, KernelSpec::poly(k));
    Real r = isoDistance(R, 1, k);
    s.volume = 2 * kPi * kPi * C * r * r;
    s.euler = 0;
    s.feature = r;
    return s;
}

/// A box skeleton [-a/2, a/2] x [-b/2, b/2] x [-c/2, c/2]: its offset surface at distance r,
/// volume by Steiner's formula abc + 2(ab + bc + ca) r + pi (a + b + c) r^2 + 4/3 pi r^3.
inline Scene boxScene(Real a = 1, Real b = 0.8, Real c = 0.6, Real R = 0.5, int k = 2) {
    Scene s;
    s.tree = box(Vec3(-a / 2, -b / 2, -c / 2), Vec3(a / 2, b / 2, c / 2), R, 1, KernelSpec::poly(k));
    Real r = isoDistance(R, 1, k);
    s.volume = a * b * c + 2 * (a * b + b * c + c * a) * r + kPi * (a + b + c) * r * r +
               4.0 / 3.0 * kPi * r * r * r;
    s.euler = 2;
    s.feature = r;
    return s;
}

/// The box blob minus an infinite cylinder of radius rho along z through it (rho < b/2, a/2):
/// genus 1. The cylinder removes pi rho^2 (c + 2r) (it crosses the flat top and bottom).
inline Scene drilledBoxScene(Real rho = 0.2) {
    Scene s = boxScene();
    Real r = isoDistance(0.5, 1, 2);
    s.tree = difference(s.tree, implicit(ImplicitShape::cylinder(rho)));
    s.volume -= kPi * rho * rho * (0.6 + 2 * r);
    s.euler = 0;
    s.feature = std::min(r, rho);
    return s;
}

/// The implicit cube with half size (m + 1/2) h about the origin: on a grid of spacing h
/// through the origin it holds the (2m + 1)^3 points with |i|, |j|, |k| <= m.
inline Scene gridCubeScene(int m, Real h) {
    Scene s;
    Real half = (m + 0.5) * h;
    s.tree = implicit(ImplicitShape::cube(Vec3::Constant(-half), Vec3::Constant(half)));
    s.volume = 8 * half * half * half;
    s.euler = 2;
    s.feature = half;
    return s;
}

/// A path in the tests' scratch directory, which is created if missing.
inline std::string tempPath(const std::string& name) {
    auto dir = std::filesystem::temp_directory_path() / "blobtree_test_polygonize";
    std::filesystem::create_directories(dir);
    return (dir / name).string();
}

}  // namespace blobtree::testing
