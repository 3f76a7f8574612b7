#pragma once
/// @file scene.h
/// Scene files (JSON, version 1; see docs/SCENE.md): a BlobTree with its field parameters,
/// named shared subtrees, a camera, lights, image settings and a material.
///
/// Loading validates the whole file before anything is built and refuses it with a
/// SceneError whose message is one line, "<file>: <json path>: <what is wrong>". Loading and
/// writing never recurse on the depth of the document or of the tree.

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/error.h>
#include <blobtree/fields/math.h>
#include <blobtree/tree/tree.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace blobtree {

/// A refused scene. what() is one line: "<file>: <json path>: <reason>" (the path is left out
/// for errors that concern the whole file, such as a file that cannot be read). Bad input
/// (ErrorKind::BadInput).
class SceneError : public Error {
  public:
    SceneError(std::string file, std::string path, std::string reason);

    const std::string& file() const { return m_file; }
    /// JSON path of the offending value, e.g. "root.children[3].radius"; may be empty.
    const std::string& path() const { return m_path; }
    const std::string& reason() const { return m_reason; }

  private:
    std::string m_file;
    std::string m_path;
    std::string m_reason;
};

/// Pinhole camera. @c fovDeg is the vertical field of view in degrees, in (0, 180).
struct Camera {
    Vec3 eye = Vec3(0, 0, 6);
    Vec3 target = Vec3::Zero();
    Vec3 up = Vec3::UnitY();
    Real fovDeg = 40;
};

enum class LightType : std::uint8_t { Point, Directional };

/// A light. A point light sits at @c position; a directional light shines along
/// @c direction (the direction the light travels, from the light towards the scene).
struct Light {
    LightType type = LightType::Point;
    Vec3 position = Vec3::Zero();
    Vec3 direction = Vec3(0, -1, 0);
    Real intensity = 1;         ///< >= 0
    Vec3 color = Vec3::Ones();  ///< linear RGB, each component >= 0
};

/// Output image size in pixels.
struct ImageSettings {
    int width = 640;
    int height = 480;
};

/// One material for the whole surface (Blinn-Phong).
struct Material {
    Vec3 color = Vec3(0.8, 0.3, 0.2);  ///< diffuse albedo, linear RGB in [0, 1]
    Real specular = 0.3;               ///< specular weight in [0, 1]
    Real shininess = 32;               ///< Phong exponent in (0, 10000]
};

/// A loaded scene.
struct Scene {
    FieldParams params;  ///< iso and cutoff
    Tree root;
    /// The "definitions" of the file in file order, each a named node (Node::name is the
    /// definition's name); every `ref` to a definition is this very node, shared.
    std::vector<std::pair<std::string, Tree>> definitions;
    std::optional<Camera> camera;  ///< unset: the renderer frames the solid's bounds
    std::vector<Light> lights;     ///< empty: the renderer uses its default lighting
    ImageSettings image;
    Material material;
};

/// Resource limits of the loader. Every one is checked before the work it bounds is done.
struct SceneLimits {
    /// Longest root-to-leaf path of the expanded tree (refs followed), in nodes.
    std::uint64_t maxDepth = 1000000;
    /// Node objects in the file (leaves, operators and refs).
    std::uint64_t maxNodes = 10000000;
    /// Leaves of the fully expanded tree (an instanced subtree counts once per use).
    std::uint64_t maxExpandedLeaves = 100000000;
    /// Nodes of the fully expanded tree.
    std::uint64_t maxExpandedNodes = 1000000000;
    /// Largest magnitude of a coordinate, length, strength, iso or matrix entry.
    Real maxMagnitude = 1e15;
    /// Largest image side and pixel count.
    int maxImageSide = 16384;
    std::int64_t maxImagePixels = std::int64_t(1) << 26;
    /// Largest file loadScene reads, in bytes.
    std::uint64_t maxFileBytes = std::uint64_t(1) << 31;
    /// Largest particle file a `particles` leaf reads, in bytes.
    std::uint64_t maxParticleFileBytes = std::uint64_t(1) << 40;
    /// Highest power of a variable in a polynomial term.
    int maxPolynomialPower = 64;
};

/// Reads and validates the scene file at @p path ("-" reads standard input, named "<stdin>").
/// Throws SceneError.
Scene loadScene(const std::string& path, const SceneLimits& limits = {});

/// Parses and validates scene JSON @p text; @p name is the file name used in messages.
/// Throws SceneError.
Scene parseScene(const std::string& text, const std::string& name, const SceneLimits& limits = {});

/// The scene as JSON that parseScene reads back to the same field: subtrees with more than
/// one parent, and every entry of Scene::definitions, are written once under "definitions"
/// (named by their definition name, else Node::name, else a generated unique name) and used
/// through `ref`; transforms are written as "matrix"; numbers are written in the shortest
/// form that reads back to the same double.
std::string writeScene(const Scene& scene);

/// Writes writeScene(@p scene) to @p path through a temporary file in the same directory that
/// is renamed on success, so @p path is never left half written. Throws std::runtime_error.
void saveScene(const Scene& scene, const std::string& path);

/// A camera looking at @p bounds (a finite, non-empty box) from the front-right-above, far
/// enough that the box's bounding sphere fits the vertical field of view @p fovDeg and the
/// horizontal one that follows from @p aspect (width / height).
Camera framingCamera(const AABB& bounds, Real aspect, Real fovDeg = 40);

/// Scene spelling of a skeleton ("point", "segment", "triangle", "polygon", "circle", "box").
const char* sceneSkeletonName(SkeletonType t);
/// Scene spelling of an implicit shape ("sphere", "cube", ..., "polynomial").
const char* sceneShapeName(ShapeType t);
/// Scene spelling of a kernel ("wyvill", "poly", "metaball", "blinn", "inverse_square",
/// "cubic_spline").
const char* sceneKernelName(KernelType t);

}  // namespace blobtree
