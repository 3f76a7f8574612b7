#pragma once
/// @file bad_cases.h
/// Scenes that break one rule each of the scene format: X(name, json, path, reason) with the
/// JSON path the error must name and a part of its reason. Shared by the loader's tests (one
/// test case each) and the command line's tests.

// clang-format off
#define BLOBTREE_BAD_SCENES(X) \
    /* ---- JSON syntax */ \
    X("syntax error", "{\"root\": {\"type\": \"point\",\n \"center\": [0,0,0] \"radius\": 1}}", "root.center", "line 2") \
    X("number overflow", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1e400}})", "root.radius", "1e400") \
    X("NaN literal", R"({"root": {"type": "point", "center": [0,0,NaN], "radius": 1}})", "root.center[2]", "line 1") \
    X("Infinity literal", R"({"root": {"type": "point", "center": [0,0,0], "radius": Infinity}})", "root.radius", "line 1") \
    X("duplicate key", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "radius": 2}})", "root.radius", "duplicate key") \
    X("duplicate top-level key", R"({"root": {"type": "paraboloid"}, "root": {"type": "paraboloid"}})", "root", "duplicate key") \
    X("invalid UTF-8", "{\"root\": {\"type\": \"ref\", \"name\": \"\xff\"}}", "root.name", "UTF-8") \
    X("trailing garbage", R"({"root": {"type": "paraboloid"}} x)", "", "end of input") \
    X("empty document", "", "", "line 1") \
    X("comment", "{\"root\": {\"type\": \"paraboloid\"} // note\n}", "root", "line 1") \
    /* ---- document */ \
    X("document not an object", R"([1, 2])", "", "must be a JSON object") \
    X("missing root", R"({"version": 1})", "root", "missing") \
    X("unknown top-level key", R"({"root": {"type": "paraboloid"}, "lights2": []})", "lights2", "unknown key") \
    X("version not 1", R"({"version": 2, "root": {"type": "paraboloid"}})", "version", "must be 1") \
    X("version a string", R"({"version": "1", "root": {"type": "paraboloid"}})", "version", "must be 1") \
    X("iso not a number", R"({"iso": "half", "root": {"type": "paraboloid"}})", "iso", "must be a number") \
    X("iso too large", R"({"iso": 1e300, "root": {"type": "paraboloid"}})", "iso", "exceeds the limit") \
    X("cutoff zero", R"({"cutoff": 0, "root": {"type": "paraboloid"}})", "cutoff", "(0, 1)") \
    X("cutoff one", R"({"cutoff": 1, "root": {"type": "paraboloid"}})", "cutoff", "(0, 1)") \
    X("definitions not an object", R"({"definitions": [], "root": {"type": "paraboloid"}})", "definitions", "must be an object") \
    /* ---- nodes: types and keys */ \
    X("node not an object", R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}, 3]}})", "root.children[1]", "must be a node object") \
    X("missing type", R"({"root": {"center": [0,0,0], "radius": 1}})", "root.type", "missing") \
    X("type not a string", R"({"root": {"type": 7}})", "root.type", "must be a string") \
    X("unknown type", R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}, {"type": "pointt", "center": [0,0,0], "radius": 1}]}})", "root.children[1].type", "unknown node type \"pointt\" (did you mean \"point\"?)") \
    X("unknown key", R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}, {"type": "point", "center": [0,0,0], "radus": 1}]}})", "root.children[1].radus", "unknown key for \"point\" (did you mean \"radius\"?)") \
    X("unknown key on an operator", R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}], "iso": 1}})", "root.iso", "unknown key for \"sum\"") \
    X("missing field", R"({"root": {"type": "point", "center": [0,0,0]}})", "root.radius", "missing") \
    X("missing center", R"({"root": {"type": "point", "radius": 1}})", "root.center", "missing") \
    X("wrong type", R"({"root": {"type": "point", "center": "origin", "radius": 1}})", "root.center", "must be an array of 3 numbers") \
    X("wrong array length", R"({"root": {"type": "point", "center": [0,0], "radius": 1}})", "root.center", "must have 3 numbers, got 2") \
    X("wrong element type", R"({"root": {"type": "point", "center": [0,null,0], "radius": 1}})", "root.center[1]", "must be a number, got null") \
    X("boolean as number", R"({"root": {"type": "point", "center": [0,0,0], "radius": true}})", "root.radius", "must be a number") \
    X("coordinate too large", R"({"root": {"type": "point", "center": [1e20,0,0], "radius": 1}})", "root.center[0]", "exceeds the limit") \
    /* ---- skeletal primitives */ \
    X("radius not positive", R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}, {"type": "paraboloid"}, {"type": "paraboloid"}, {"type": "point", "center": [0,0,0], "radius": -1}]}})", "root.children[3].radius", "must be > 0, got -1") \
    X("radius zero", R"({"root": {"type": "segment", "a": [0,0,0], "b": [1,0,0], "radius": 0}})", "root.radius", "> 0") \
    X("zero strength", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "strength": 0}})", "root.strength", "non-zero") \
    X("unknown kernel", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "gauss"}})", "root.kernel", "unknown kernel \"gauss\"") \
    X("kernel not a string", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": 3}})", "root.kernel", "must be a string") \
    X("exponent on another kernel", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "exponent": 2}})", "root.exponent", "kernel \"poly\" only") \
    X("blobbiness on another kernel", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "poly", "blobbiness": 2}})", "root.blobbiness", "kernel \"blinn\" only") \
    X("poly exponent not an integer", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "poly", "exponent": 2.5}})", "root.exponent", "must be an integer") \
    X("poly exponent zero", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "poly", "exponent": 0}})", "root.exponent", "[1, 16]") \
    X("poly exponent too large", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "poly", "exponent": 17}})", "root.exponent", "[1, 16]") \
    X("blinn blobbiness not positive", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "blinn", "blobbiness": 0}})", "root.blobbiness", "> 0") \
    X("zero-length segment", R"({"root": {"type": "segment", "a": [1,2,3], "b": [1,2,3], "radius": 1}})", "root.b", "zero length") \
    X("degenerate triangle", R"({"root": {"type": "triangle", "vertices": [[0,0,0],[1,1,1],[2,2,2]], "radius": 1}})", "root.vertices", "degenerate") \
    X("triangle with 4 vertices", R"({"root": {"type": "triangle", "vertices": [[0,0,0],[1,0,0],[0,1,0],[1,1,0]], "radius": 1}})", "root.vertices", "must have 3 points, got 4") \
    X("triangle vertex not a point", R"({"root": {"type": "triangle", "vertices": [[0,0,0],[1,0,0],[0,1]], "radius": 1}})", "root.vertices[2]", "must have 3 numbers") \
    X("polygon with 2 vertices", R"({"root": {"type": "polygon", "vertices": [[0,0,0],[1,0,0]], "radius": 1}})", "root.vertices", "at least 3") \
    X("degenerate polygon", R"({"root": {"type": "polygon", "vertices": [[0,0,0],[1,0,0],[2,0,0],[3,0,0]], "radius": 1}})", "root.vertices", "degenerate") \
    X("non-coplanar polygon", R"({"root": {"type": "polygon", "vertices": [[0,0,0],[1,0,0],[1,1,0],[0,1,0.5]], "radius": 1}})", "root.vertices[", "coplanar") \
    X("self-intersecting polygon", R"({"root": {"type": "polygon", "vertices": [[0,0,0],[2,2,0],[2,0,0],[0,1,0]], "radius": 1}})", "root.vertices", "not simple") \
    X("circle zero normal", R"({"root": {"type": "circle", "center": [0,0,0], "normal": [0,0,0], "circle_radius": 1, "radius": 0.5}})", "root.normal", "non-zero") \
    X("circle radius not positive", R"({"root": {"type": "circle", "center": [0,0,0], "normal": [0,0,1], "circle_radius": -2, "radius": 0.5}})", "root.circle_radius", "> 0") \
    X("box min above max", R"({"root": {"type": "box", "min": [0,0,0], "max": [1,-1,1], "radius": 0.5}})", "root.max", "min") \
    /* ---- implicit shapes */ \
    X("sphere radius not positive", R"({"root": {"type": "sphere", "center": [0,0,0], "radius": 0}})", "root.radius", "> 0") \
    X("sphere with a kernel", R"({"root": {"type": "sphere", "center": [0,0,0], "radius": 1, "kernel": "poly"}})", "root.kernel", "unknown key for \"sphere\"") \
    X("cube min not below max", R"({"root": {"type": "cube", "min": [0,0,0], "max": [1,0,1]}})", "root.max", "exceed min") \
    X("torus minor not positive", R"({"root": {"type": "torus", "major": 1, "minor": 0}})", "root.minor", "> 0") \
    X("torus major not positive", R"({"root": {"type": "torus", "major": -1, "minor": 0.2}})", "root.major", "> 0") \
    X("cylinder radius not positive", R"({"root": {"type": "cylinder", "radius": -3}})", "root.radius", "> 0") \
    X("quadric wrong count", R"({"root": {"type": "quadric", "coefficients": [1,1,1,0,0,0,0,0,0]}})", "root.coefficients", "must have 10 numbers, got 9") \
    X("quadric constant", R"({"root": {"type": "quadric", "coefficients": [0,0,0,0,0,0,0,0,0,-1]}})", "root.coefficients", "constant") \
    X("superellipsoid exponent too small", R"({"root": {"type": "superellipsoid", "exponents": [0.001, 1]}})", "root.exponents[0]", "[0.01, 100]") \
    X("superellipsoid exponent too large", R"({"root": {"type": "superellipsoid", "exponents": [1, 101]}})", "root.exponents[1]", "[0.01, 100]") \
    X("supertoroid exponent out of range", R"({"root": {"type": "supertoroid", "major": 1, "minor": 0.3, "exponents": [1, 0]}})", "root.exponents[1]", "[0.01, 100]") \
    X("ratioquadric exponent zero", R"({"root": {"type": "ratioquadric", "exponents": [0.5, 0, 0.5]}})", "root.exponents[1]", "(0, 1]") \
    X("ratioquadric exponent above one", R"({"root": {"type": "ratioquadric", "exponents": [0.5, 0.5, 1.5]}})", "root.exponents[2]", "(0, 1]") \
    X("polynomial fractional power", R"({"root": {"type": "polynomial", "terms": [[1, 2, 0, 0], [1, 0, 1.5, 0]]}})", "root.terms[1][2]", "must be an integer") \
    X("polynomial negative power", R"({"root": {"type": "polynomial", "terms": [[1, 2, 0, 0], [-1, 0, 0, -1]]}})", "root.terms[1][3]", "[0, 64]") \
    X("polynomial degree too high", R"({"root": {"type": "polynomial", "terms": [[1, 30, 30, 30], [-1, 0, 0, 0]]}})", "root.terms[0]", "at most 64") \
    X("polynomial term length", R"({"root": {"type": "polynomial", "terms": [[1, 2, 0]]}})", "root.terms[0]", "[c, i, j, k]") \
    X("polynomial no terms", R"({"root": {"type": "polynomial", "terms": []}})", "root.terms", "empty") \
    /* ---- operators */ \
    X("sum without children", R"({"root": {"type": "sum", "children": []}})", "root.children", "at least one") \
    X("union without children", R"({"root": {"type": "union", "children": []}})", "root.children", "at least one") \
    X("children not an array", R"({"root": {"type": "max", "children": {"type": "paraboloid"}}})", "root.children", "must be an array") \
    X("missing children", R"({"root": {"type": "min"}})", "root.children", "missing") \
    X("difference with one child", R"({"root": {"type": "difference", "children": [{"type": "paraboloid"}]}})", "root.children", "exactly 2") \
    X("difference with three children", R"({"root": {"type": "difference", "children": [{"type": "paraboloid"}, {"type": "paraboloid"}, {"type": "paraboloid"}]}})", "root.children", "exactly 2") \
    X("bad grandchild", R"({"root": {"type": "sum", "children": [{"type": "max", "children": [{"type": "paraboloid"}, {"type": "sphere", "center": [0,0,0], "radius": -1}]}]}})", "root.children[0].children[1].radius", "> 0") \
    /* ---- transforms */ \
    X("transform missing child", R"({"root": {"type": "transform", "translate": [1,0,0]}})", "root.child", "missing") \
    X("singular scale", R"({"root": {"type": "transform", "scale": [1,0,1], "child": {"type": "paraboloid"}}})", "root.scale", "singular") \
    X("zero uniform scale", R"({"root": {"type": "transform", "scale": 0, "child": {"type": "paraboloid"}}})", "root.scale", "singular") \
    X("scale wrong type", R"({"root": {"type": "transform", "scale": "big", "child": {"type": "paraboloid"}}})", "root.scale", "a number or an array of 3 numbers") \
    X("rotate zero axis", R"({"root": {"type": "transform", "rotate": {"axis": [0,0,0], "degrees": 30}, "child": {"type": "paraboloid"}}})", "root.rotate.axis", "zero vector") \
    X("rotate missing degrees", R"({"root": {"type": "transform", "rotate": {"axis": [0,0,1]}, "child": {"type": "paraboloid"}}})", "root.rotate.degrees", "missing") \
    X("rotate unknown key", R"({"root": {"type": "transform", "rotate": {"axis": [0,0,1], "degrees": 3, "radians": 1}, "child": {"type": "paraboloid"}}})", "root.rotate.radians", "unknown key") \
    X("matrix not affine", R"({"root": {"type": "transform", "matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]], "child": {"type": "paraboloid"}}})", "root.matrix[3]", "[0, 0, 0, 1]") \
    X("matrix wrong shape", R"({"root": {"type": "transform", "matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0]], "child": {"type": "paraboloid"}}})", "root.matrix", "4x4") \
    X("matrix row length", R"({"root": {"type": "transform", "matrix": [[1,0,0,0],[0,1,0],[0,0,1,0],[0,0,0,1]], "child": {"type": "paraboloid"}}})", "root.matrix[1]", "must have 4 numbers, got 3") \
    X("singular matrix", R"({"root": {"type": "transform", "matrix": [[1,2,3,0],[2,4,6,0],[0,0,1,0],[0,0,0,1]], "child": {"type": "paraboloid"}}})", "root.matrix", "singular") \
    X("bad node under a transform", R"({"root": {"type": "transform", "translate": [1,0,0], "child": {"type": "point", "center": [0,0,0], "radius": 1, "strength": 0}}})", "root.child.strength", "non-zero") \
    /* ---- refs and definitions */ \
    X("unknown ref", R"({"definitions": {"arm": {"type": "paraboloid"}}, "root": {"type": "sum", "children": [{"type": "paraboloid"}, {"type": "ref", "name": "amr"}]}})", "root.children[1].name", "unknown definition \"amr\" (did you mean \"arm\"?)") \
    X("ref name not a string", R"({"root": {"type": "ref", "name": 3}})", "root.name", "must be a string") \
    X("ref missing name", R"({"root": {"type": "ref"}})", "root.name", "missing") \
    X("self reference", R"({"definitions": {"a": {"type": "sum", "children": [{"type": "ref", "name": "a"}]}}, "root": {"type": "ref", "name": "a"}})", "definitions.a.children[0].name", "cyclic reference: a -> a") \
    X("reference cycle", R"({"definitions": {"a": {"type": "transform", "translate": [1,0,0], "child": {"type": "ref", "name": "b"}}, "b": {"type": "max", "children": [{"type": "paraboloid"}, {"type": "ref", "name": "a"}]}}, "root": {"type": "paraboloid"}})", "definitions.b.children[1].name", "cyclic reference: a -> b -> a") \
    X("bad definition", R"({"definitions": {"wing": {"type": "segment", "a": [0,0,0], "b": [0,0,0], "radius": 1}}, "root": {"type": "paraboloid"}})", "definitions.wing.b", "zero length") \
    X("definition name needing quotes", R"({"definitions": {"left arm": {"type": "torus", "major": 1, "minor": -1}}, "root": {"type": "ref", "name": "left arm"}})", "definitions[\"left arm\"].minor", "> 0") \
    /* ---- camera, lights, image, material */ \
    X("camera eye equals target", R"({"root": {"type": "paraboloid"}, "camera": {"eye": [1,2,3], "target": [1,2,3]}})", "camera.target", "must differ from the eye") \
    X("camera up parallel to view", R"({"root": {"type": "paraboloid"}, "camera": {"eye": [0,5,0], "target": [0,0,0], "up": [0,1,0]}})", "camera.up", "parallel") \
    X("camera up zero", R"({"root": {"type": "paraboloid"}, "camera": {"eye": [0,0,5], "target": [0,0,0], "up": [0,0,0]}})", "camera.up", "zero vector") \
    X("camera fov out of range", R"({"root": {"type": "paraboloid"}, "camera": {"eye": [0,0,5], "target": [0,0,0], "fov_deg": 180}})", "camera.fov_deg", "(0, 180)") \
    X("camera missing eye", R"({"root": {"type": "paraboloid"}, "camera": {"target": [0,0,0]}})", "camera.eye", "missing") \
    X("camera unknown key", R"({"root": {"type": "paraboloid"}, "camera": {"eye": [0,0,5], "target": [0,0,0], "fov": 30}})", "camera.fov", "did you mean \"fov_deg\"?") \
    X("lights not an array", R"({"root": {"type": "paraboloid"}, "lights": {"type": "point", "position": [1,1,1]}})", "lights", "must be an array") \
    X("unknown light type", R"({"root": {"type": "paraboloid"}, "lights": [{"type": "spot", "position": [1,1,1]}]})", "lights[0].type", "unknown light type") \
    X("point light with a direction", R"({"root": {"type": "paraboloid"}, "lights": [{"type": "point", "position": [1,1,1]}, {"type": "point", "position": [1,1,1], "direction": [0,-1,0]}]})", "lights[1].direction", "unknown key for a point light") \
    X("directional light zero direction", R"({"root": {"type": "paraboloid"}, "lights": [{"type": "directional", "direction": [0,0,0]}]})", "lights[0].direction", "zero vector") \
    X("light negative intensity", R"({"root": {"type": "paraboloid"}, "lights": [{"type": "point", "position": [1,1,1], "intensity": -1}]})", "lights[0].intensity", ">= 0") \
    X("light negative color", R"({"root": {"type": "paraboloid"}, "lights": [{"type": "point", "position": [1,1,1], "color": [1,-0.5,1]}]})", "lights[0].color[1]", "must be in") \
    X("image width zero", R"({"root": {"type": "paraboloid"}, "image": {"width": 0, "height": 10}})", "image.width", "[1, 16384]") \
    X("image height not an integer", R"({"root": {"type": "paraboloid"}, "image": {"width": 10, "height": 10.5}})", "image.height", "must be an integer") \
    X("image too large", R"({"root": {"type": "paraboloid"}, "image": {"width": 16384, "height": 16384}})", "image", "exceeds the limit") \
    X("image side too large", R"({"root": {"type": "paraboloid"}, "image": {"width": 100000}})", "image.width", "[1, 16384]") \
    X("material color above one", R"({"root": {"type": "paraboloid"}, "material": {"color": [0.5, 1.5, 0.5]}})", "material.color[1]", "[0, 1]") \
    X("material specular out of range", R"({"root": {"type": "paraboloid"}, "material": {"specular": 2}})", "material.specular", "[0, 1]") \
    X("material shininess not positive", R"({"root": {"type": "paraboloid"}, "material": {"shininess": 0}})", "material.shininess", "(0, 10000]")
// clang-format on
