/// A stick figure of segment primitives: torso, neck, shoulders, hips; one arm and one leg
/// subtree, each used twice (mirrored by a negative scale) through transforms.
///
/// Usage: example_figure [OUT.json]

#include "example_common.h"

using namespace blobtree;

namespace {

/// An arm hanging from the shoulder at the origin: upper arm, forearm, hand.
Tree arm() {
    return sum({segment(Vec3(0, 0, 0), Vec3(0.12, -0.75, 0), 0.36),
                segment(Vec3(0.12, -0.75, 0), Vec3(0.18, -1.45, 0.28), 0.32),
                point(Vec3(0.2, -1.6, 0.34), 0.44)})
        .named("arm");
}

/// A leg from the hip at the origin: thigh, shin, foot.
Tree leg() {
    return sum({segment(Vec3(0, 0, 0), Vec3(0.04, -0.95, 0.06), 0.46),
                segment(Vec3(0.04, -0.95, 0.06), Vec3(0.04, -1.9, 0), 0.4),
                segment(Vec3(0.04, -1.98, -0.02), Vec3(0.06, -2.02, 0.36), 0.36, 1,
                        KernelSpec::poly(2))})
        .named("leg");
}

Scene build() {
    Tree armTree = arm(), legTree = leg();
    std::vector<Tree> parts{
        segment(Vec3(0, 0.25, 0), Vec3(0, 1.35, 0), 0.8),              // torso
        segment(Vec3(-0.34, 0.12, 0), Vec3(0.34, 0.12, 0), 0.6),       // hips
        segment(Vec3(-0.56, 1.38, 0), Vec3(0.56, 1.38, 0), 0.5),       // shoulders
        segment(Vec3(0, 1.4, 0), Vec3(0, 1.82, 0.02), 0.4),            // neck
        point(Vec3(0, 2.15, 0.04), 1.0),                               // head
        point(Vec3(0, 2.15, 0.48), 0.3, 0.8, KernelSpec::metaball()),  // nose
        // Right arm raised a little, left arm mirrored
        armTree.rotated(Vec3::UnitZ(), 20).translated(Vec3(0.62, 1.38, 0)),
        armTree.scaled(Vec3(-1, 1, 1)).rotated(Vec3::UnitZ(), -8).translated(Vec3(-0.62, 1.38, 0)),
        legTree.translated(Vec3(0.3, 0.1, 0)),
        legTree.scaled(Vec3(-1, 1, 1)).rotated(Vec3::UnitX(), -12).translated(Vec3(-0.3, 0.1, 0)),
    };
    Scene scene;
    scene.root = sum(parts);
    scene.definitions = {{"arm", armTree}, {"leg", legTree}};
    scene.camera = Camera{Vec3(2.4, 1.4, 8.5), Vec3(0, 0.15, 0), Vec3::UnitY(), 45};
    scene.lights.push_back(
        Light{LightType::Directional, Vec3::Zero(), Vec3(-1, -1.5, -1), 1.0, Vec3::Ones()});
    scene.material.color = Vec3(0.3, 0.55, 0.85);
    scene.image = ImageSettings{480, 640};
    return scene;
}

}  // namespace

int main(int argc, char** argv) {
    return examples::runExample(
        argc, argv, "stick figure of segments", build,
        {Vec3(0, 0.8, 0), Vec3(0, 2.1, 0), Vec3(0.75, 0.3, 0.2), Vec3(0, -1, 0), Vec3(3, 0, 0)});
}
