/// Scene loading: JSON text -> validated DOM -> Scene. The document's sections (version, iso,
/// cutoff, camera, lights, image, material) are read here, its trees by TreeReader.

#include <blobtree/io/file.h>
#include <blobtree/scene/scene.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "json_input.h"
#include "tree_reader.h"

namespace blobtree {

namespace {

using detail::formatReal;
using detail::json;
using detail::JsonInput;
using detail::Where;

Camera readCamera(const JsonInput& in, const json& v, const Where& w) {
    in.object(v, w);
    in.checkKeys(v, w, {"eye", "target", "up", "fov_deg"}, "\"camera\"", false);
    Camera cam;
    cam.eye = in.requireVec3(v, w, "eye");
    cam.target = in.requireVec3(v, w, "target");
    if (const json* up = JsonInput::find(v, "up")) cam.up = in.vec3(*up, w.key("up"));
    cam.fovDeg = in.optionalReal(v, w, "fov_deg", cam.fovDeg);
    if (!(cam.fovDeg > 0 && cam.fovDeg < 180)) {
        in.fail(w.key("fov_deg"), "must be in (0, 180) degrees, got " + formatReal(cam.fovDeg));
    }
    Vec3 view = cam.target - cam.eye;
    Real size = std::max(cam.eye.norm(), cam.target.norm());
    if (!(view.norm() > size * 1e-12)) {
        in.fail(w.key("target"), "must differ from the eye (the view direction is zero)");
    }
    if (!(cam.up.norm() > 0)) in.fail(w.key("up"), "must not be the zero vector");
    Real sine = view.normalized().cross(cam.up.normalized()).norm();
    if (!(sine > 1e-6)) in.fail(w.key("up"), "is parallel to the view direction");
    return cam;
}

/// A linear RGB colour, each component in [0, @p hi].
Vec3 readColor(const JsonInput& in, const json& v, const Where& w, Real hi) {
    Vec3 c = in.vec3(v, w);
    for (int i = 0; i < 3; ++i) {
        if (!(c[i] >= 0 && c[i] <= hi)) {
            in.fail(w.at(i), "must be in [0, " + formatReal(hi) + "], got " + formatReal(c[i]));
        }
    }
    return c;
}

Light readLight(const JsonInput& in, const json& v, const Where& w) {
    const json& lj = in.object(v, w);
    Light light;
    const std::string& type = in.string(in.require(lj, w, "type"), w.key("type"));
    if (type == "point") {
        light.type = LightType::Point;
        in.checkKeys(lj, w, {"position", "intensity", "color"}, "a point light", true);
        light.position = in.requireVec3(lj, w, "position");
    } else if (type == "directional") {
        light.type = LightType::Directional;
        in.checkKeys(lj, w, {"direction", "intensity", "color"}, "a directional light", true);
        light.direction = in.requireVec3(lj, w, "direction");
        if (!(light.direction.norm() > 0)) {
            in.fail(w.key("direction"), "must not be the zero vector");
        }
    } else {
        std::vector<const char*> types = {"point", "directional"};
        in.fail(w.key("type"), "unknown light type \"" + type + "\"" +
                                   detail::suggestion(type, types) +
                                   "; expected point or directional");
    }
    light.intensity = in.optionalReal(lj, w, "intensity", 1);
    if (!(light.intensity >= 0)) {
        in.fail(w.key("intensity"), "must be >= 0, got " + formatReal(light.intensity));
    }
    if (const json* c = JsonInput::find(lj, "color")) {
        light.color = readColor(in, *c, w.key("color"), in.limits().maxMagnitude);
    }
    return light;
}

std::vector<Light> readLights(const JsonInput& in, const json& v, const Where& w) {
    in.array(v, w, "an array of lights");
    constexpr std::size_t kMaxLights = 1024;
    if (v.size() > kMaxLights) {
        in.fail(w, "more than " + std::to_string(kMaxLights) + " lights");
    }
    std::vector<Light> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
        out.push_back(readLight(in, v[i], w.at(static_cast<std::int64_t>(i))));
    }
    return out;
}

ImageSettings readImage(const JsonInput& in, const json& v, const Where& w) {
    in.object(v, w);
    in.checkKeys(v, w, {"width", "height"}, "\"image\"", false);
    const SceneLimits& limits = in.limits();
    ImageSettings img;
    if (const json* x = JsonInput::find(v, "width")) {
        img.width = static_cast<int>(in.integer(*x, w.key("width"), 1, limits.maxImageSide));
    }
    if (const json* y = JsonInput::find(v, "height")) {
        img.height = static_cast<int>(in.integer(*y, w.key("height"), 1, limits.maxImageSide));
    }
    if (std::int64_t(img.width) * img.height > limits.maxImagePixels) {
        in.fail(w, "width x height = " + std::to_string(std::int64_t(img.width) * img.height) +
                       " pixels exceeds the limit " + std::to_string(limits.maxImagePixels));
    }
    return img;
}

Material readMaterial(const JsonInput& in, const json& v, const Where& w) {
    in.object(v, w);
    in.checkKeys(v, w, {"color", "specular", "shininess"}, "\"material\"", false);
    Material m;
    if (const json* c = JsonInput::find(v, "color")) m.color = readColor(in, *c, w.key("color"), 1);
    m.specular = in.optionalReal(v, w, "specular", m.specular);
    if (!(m.specular >= 0 && m.specular <= 1)) {
        in.fail(w.key("specular"), "must be in [0, 1], got " + formatReal(m.specular));
    }
    m.shininess = in.optionalReal(v, w, "shininess", m.shininess);
    if (!(m.shininess > 0 && m.shininess <= 10000)) {
        in.fail(w.key("shininess"), "must be in (0, 10000], got " + formatReal(m.shininess));
    }
    return m;
}

/// "version", "iso" and "cutoff" of the document @p doc.
FieldParams readFieldParams(const JsonInput& in, const json& doc, const Where& top) {
    if (const json* v = JsonInput::find(doc, "version")) {
        if (!v->is_number() || v->get<Real>() != 1) {
            in.fail(top.key("version"), "must be 1, got " + detail::describeValue(*v));
        }
    }
    FieldParams params;
    params.iso = in.optionalReal(doc, top, "iso", params.iso);
    if (const json* c = JsonInput::find(doc, "cutoff")) {
        Real cutoff = in.real(*c, top.key("cutoff"));
        if (!(cutoff > 0 && cutoff < 1)) {
            in.fail(top.key("cutoff"), "must be in (0, 1), got " + formatReal(cutoff));
        }
        params.cutoff = cutoff;
    }
    return params;
}

/// The scene of the document @p doc: its sections first, then its trees.
Scene readDocument(JsonInput& in, const json& doc) {
    Where top;
    in.object(doc, top, "a JSON object (the scene)");
    in.checkKeys(doc, top,
                 {"version", "iso", "cutoff", "definitions", "root", "camera", "lights", "image",
                  "material"},
                 "the scene", false);
    Scene scene;
    scene.params = readFieldParams(in, doc, top);
    const json& root = in.require(doc, top, "root");
    if (const json* c = JsonInput::find(doc, "camera"))
        scene.camera = readCamera(in, *c, top.key("camera"));
    if (const json* l = JsonInput::find(doc, "lights"))
        scene.lights = readLights(in, *l, top.key("lights"));
    if (const json* i = JsonInput::find(doc, "image"))
        scene.image = readImage(in, *i, top.key("image"));
    if (const json* m = JsonInput::find(doc, "material"))
        scene.material = readMaterial(in, *m, top.key("material"));

    detail::TreeReader trees(in);
    if (const json* defs = JsonInput::find(doc, "definitions")) {
        scene.definitions = trees.readDefinitions(*defs, top.key("definitions"));
    }
    scene.root = trees.readRoot(root);
    return scene;
}

}  // namespace

Scene parseScene(const std::string& text, const std::string& name, const SceneLimits& limits) {
    json doc;
    detail::JsonParseFailure failure;
    // Arrays and objects nest about two levels per tree level
    std::size_t nesting = static_cast<std::size_t>(
        std::min<std::uint64_t>(2 * limits.maxDepth + 16, std::uint64_t(1) << 40));
    if (!detail::parseJsonDocument(text, nesting, doc, failure)) {
        throw SceneError(name, failure.path, failure.reason);
    }
    JsonInput in(name, limits);
    return readDocument(in, doc);
}

Scene loadScene(const std::string& path, const SceneLimits& limits) {
    std::string name = path == "-" ? "<stdin>" : path, text;
    try {
        text = path == "-" ? readStream(stdin, name, limits.maxFileBytes)
                           : readFile(path, limits.maxFileBytes);
    } catch (const IoError& e) {
        throw SceneError(name, "", e.reason());
    }
    return parseScene(text, name, limits);
}

}  // namespace blobtree
