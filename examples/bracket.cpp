/// A CSG part: an L-shaped bracket of box-skeleton blobs with a triangle gusset, minus three
/// holes (infinite implicit cylinders turned into place by transforms) by `difference`.
///
/// Usage: example_bracket [OUT.json]

#include "example_common.h"

using namespace blobtree;

namespace {

Scene build() {
    // Rounded plates: a thin box skeleton with a short support radius
    Tree base = box(Vec3(-2, -0.05, -1), Vec3(2, 0.05, 1), 0.5);
    Tree wall = box(Vec3(-2.05, 0, -1), Vec3(-1.95, 2.2, 1), 0.5);
    Tree gusset = triangle(Vec3(-1.9, 0.1, 0), Vec3(-0.6, 0.1, 0), Vec3(-1.9, 1.4, 0), 0.4);
    Tree body = sum({base, wall, gusset});

    // Holes: the cylinder's axis is z; turn it to y for the base and to x for the wall
    Tree drill = implicit(ImplicitShape::cylinder(0.28)).named("drill");
    Tree holes = max({drill.rotated(Vec3::UnitX(), 90).translated(Vec3(0.6, 0, -0.45)),
                      drill.rotated(Vec3::UnitX(), 90).translated(Vec3(1.4, 0, 0.45)),
                      drill.rotated(Vec3::UnitY(), 90).translated(Vec3(0, 1.5, 0))});

    Scene scene;
    scene.root = difference(body, holes);
    scene.camera = Camera{Vec3(4, 3.5, 6), Vec3(0, 0.6, 0), Vec3::UnitY(), 40};
    scene.lights.push_back(
        Light{LightType::Directional, Vec3::Zero(), Vec3(-0.6, -1, -0.4), 1.0, Vec3::Ones()});
    scene.lights.push_back(
        Light{LightType::Point, Vec3(5, 2, -4), Vec3::Zero(), 0.3, Vec3::Ones()});
    scene.material = Material{Vec3(0.6, 0.62, 0.66), 0.6, 64};
    return scene;
}

}  // namespace

int main(int argc, char** argv) {
    return examples::runExample(argc, argv, "L bracket: box blobs minus cylinders", build,
                                {Vec3(0, 0, 0.9), Vec3(0.6, 0, -0.45), Vec3(1.4, 0, 0.45),
                                 Vec3(-2, 1.5, 0), Vec3(-2, 1, 0.7)});
}
