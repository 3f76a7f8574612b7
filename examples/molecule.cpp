/// A caffeine molecule (C8H10N4O2) of point primitives: one blob per atom, blended by a sum.
/// The three methyl groups are one shared subtree placed by three transforms (instancing).
///
/// Usage: example_molecule [OUT.json]

#include <cmath>
#include <vector>

#include "example_common.h"

using namespace blobtree;

namespace {

/// Support radius per element: the isolated atom's surface (f = 0.5, Wyvill K(1/2) = 1/2)
/// lies at half of it.
constexpr Real kCarbon = 1.7, kNitrogen = 1.6, kOxygen = 1.6, kHydrogen = 1.2;

Vec3 polar(const Vec3& c, Real r, Real degrees) {
    Real t = degrees * kPi / 180;
    return c + r * Vec3(std::cos(t), std::sin(t), 0);
}

/// A methyl group in its own frame: carbon at the origin bonded along -x, three hydrogens.
Tree methyl() {
    std::vector<Tree> atoms{point(Vec3::Zero(), kCarbon)};
    // Tetrahedral hydrogens: 109.5 degrees from the bond, spread 120 degrees about it
    Real c = std::cos(109.5 * kPi / 180), s = std::sin(109.5 * kPi / 180);
    for (int i = 0; i < 3; ++i) {
        Real phi = (90 + 120 * i) * kPi / 180;
        Vec3 h = 1.09 * Vec3(-c, s * std::cos(phi), s * std::sin(phi));
        atoms.push_back(point(h, kHydrogen, 0.8, KernelSpec::poly(3)));
    }
    return sum(atoms).named("methyl");
}

/// The methyl group bonded to the atom at @p at, pointing away from @p ringCenter.
Tree placedMethyl(const Tree& group, const Vec3& at, const Vec3& ringCenter) {
    Vec3 d = (at - ringCenter).normalized();
    Real degrees = std::atan2(d.y(), d.x()) * 180 / kPi;
    return group.rotated(Vec3::UnitZ(), degrees).translated(at + 1.47 * d);
}

Scene build() {
    // Purine core: a regular hexagon (N1 C2 N3 C4 C5 C6) fused with a pentagon (C4 C5 N7 C8 N9)
    const Real bond = 1.4;
    Vec3 hexCenter = Vec3::Zero();
    Vec3 n1 = polar(hexCenter, bond, 150), c2 = polar(hexCenter, bond, -150),
         n3 = polar(hexCenter, bond, -90), c4 = polar(hexCenter, bond, -30),
         c5 = polar(hexCenter, bond, 30), c6 = polar(hexCenter, bond, 90);
    Real apothem = bond / (2 * std::tan(36 * kPi / 180));
    Real circum = bond / (2 * std::sin(36 * kPi / 180));
    Vec3 pentCenter(c5.x() + apothem, 0, 0);
    Vec3 n7 = polar(pentCenter, circum, 72), c8 = polar(pentCenter, circum, 0),
         n9 = polar(pentCenter, circum, -72);

    std::vector<Tree> atoms;
    for (const Vec3& c : {c2, c4, c5, c6, c8}) atoms.push_back(point(c, kCarbon));
    for (const Vec3& n : {n1, n3, n7, n9}) atoms.push_back(point(n, kNitrogen));
    // Carbonyl oxygens on C2 and C6, the hydrogen on C8
    for (const Vec3& c : {c2, c6}) {
        atoms.push_back(point(c + 1.23 * (c - hexCenter).normalized(), kOxygen, 1.1));
    }
    atoms.push_back(
        point(c8 + 1.08 * (c8 - pentCenter).normalized(), kHydrogen, 0.8, KernelSpec::poly(3)));
    // Methyls on N1, N3 and N7: one subtree, three instances
    Tree group = methyl();
    atoms.push_back(placedMethyl(group, n1, hexCenter));
    atoms.push_back(placedMethyl(group, n3, hexCenter));
    atoms.push_back(placedMethyl(group, n7, pentCenter));

    Scene scene;
    scene.root = sum(atoms).translated(Vec3(-0.8, 0, 0));
    scene.definitions.emplace_back("methyl", group);
    scene.camera = Camera{Vec3(1.5, 4, 11), Vec3(0, 0, 0), Vec3::UnitY(), 40};
    scene.lights.push_back(
        Light{LightType::Directional, Vec3::Zero(), Vec3(-0.5, -1, -0.8), 0.85, Vec3::Ones()});
    scene.lights.push_back(
        Light{LightType::Point, Vec3(-6, 3, 6), Vec3::Zero(), 0.4, Vec3(0.8, 0.9, 1)});
    scene.material.color = Vec3(0.45, 0.55, 0.8);
    return scene;
}

}  // namespace

int main(int argc, char** argv) {
    return examples::runExample(argc, argv, "caffeine (C8H10N4O2) of point primitives", build,
                                {Vec3(-0.8, 0, 0), Vec3(0.4, 0, 0), Vec3(0, 0, 2), Vec3(6, 0, 0)});
}
