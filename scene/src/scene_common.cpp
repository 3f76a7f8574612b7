#include <blobtree/scene/scene.h>

#include <algorithm>
#include <cmath>

namespace blobtree {

namespace {

/// The message on one line: line breaks become spaces.
std::string oneLine(std::string s) {
    for (char& c : s) {
        if (c == '\n' || c == '\r') c = ' ';
    }
    return s;
}

std::string composeMessage(const std::string& file, const std::string& path,
                           const std::string& reason) {
    std::string msg = file;
    if (!path.empty()) msg += ": " + path;
    msg += ": " + reason;
    return oneLine(msg);
}

}  // namespace

SceneError::SceneError(std::string file, std::string path, std::string reason)
    : Error(ErrorKind::BadInput, composeMessage(file, path, reason)),
      m_file(std::move(file)),
      m_path(std::move(path)),
      m_reason(std::move(reason)) {}

const char* sceneSkeletonName(SkeletonType t) { return skeletonName(t); }

const char* sceneShapeName(ShapeType t) { return shapeName(t); }

const char* sceneKernelName(KernelType t) { return kernelName(t); }

Camera framingCamera(const AABB& bounds, Real aspect, Real fovDeg) {
    Camera cam;
    cam.fovDeg = fovDeg;
    if (!bounds.isFinite() || !(aspect > 0) || !std::isfinite(aspect)) return cam;
    Vec3 center = bounds.center();
    Real radius = 0.5 * bounds.diagonal();
    if (!(radius > 0)) radius = std::max(Real(1), center.norm() * Real(1e-3));
    // The narrower of the vertical and horizontal fields of view must hold the sphere
    Real halfV = 0.5 * fovDeg * kPi / 180;
    Real halfH = std::atan(std::tan(halfV) * aspect);
    Real half = std::min(halfV, halfH);
    Real distance = 1.05 * radius / std::sin(half);
    Vec3 direction = Vec3(0.45, 0.35, 1.0).normalized();
    cam.target = center;
    cam.eye = center + distance * direction;
    cam.up = Vec3::UnitY();
    return cam;
}

}  // namespace blobtree
