#pragma once
/// @file render_settings.h
/// From a loaded scene to the renderer's settings (camera framing the solid when the scene
/// has none).

#include <blobtree/raymarch/render.h>
#include <blobtree/scene/scene.h>

namespace blobtree::cli {

inline RenderSettings renderSettingsFor(const Scene& scene, const Program& program, int width,
                                        int height) {
    RenderSettings s;
    s.width = width;
    s.height = height;
    Camera cam;
    if (scene.camera) {
        cam = *scene.camera;
    } else if (program.bounds().isFinite()) {
        cam = framingCamera(program.bounds(), Real(width) / Real(height));
    } else if (program.extent().isFinite()) {
        cam = framingCamera(program.extent(), Real(width) / Real(height));
    }
    s.camera.eye = cam.eye;
    s.camera.target = cam.target;
    s.camera.up = cam.up;
    s.camera.fovDeg = cam.fovDeg;
    for (const Light& l : scene.lights) {
        RenderLight r;
        r.type = l.type == LightType::Point ? RenderLight::Type::Point : RenderLight::Type::Directional;
        r.position = l.position;
        r.direction = l.direction;
        r.intensity = l.intensity;
        r.color = l.color;
        s.lights.push_back(r);
    }
    s.material.color = scene.material.color;
    s.material.specular = scene.material.specular;
    s.material.shininess = scene.material.shininess;
    return s;
}

}  // namespace blobtree::cli
