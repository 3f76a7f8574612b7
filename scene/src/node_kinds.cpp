#include "node_kinds.h"

#include <initializer_list>
#include <iterator>

namespace blobtree::detail {

namespace {

/// The keys every skeletal primitive takes after its skeleton's parameters.
const char* const kSkeletalKeys[] = {"radius", "strength", "kernel", "exponent", "blobbiness"};

struct OperatorName {
    const char* name;
    OperatorKind op;
    std::vector<const char*> keys;
};

const std::vector<OperatorName>& operatorNames() {
    static const std::vector<OperatorName> table = {
        {"sum", OperatorKind::Sum, {"children"}},
        {"blend", OperatorKind::Sum, {"children"}},
        {"max", OperatorKind::Max, {"children"}},
        {"union", OperatorKind::Max, {"children"}},
        {"min", OperatorKind::Min, {"children"}},
        {"intersection", OperatorKind::Min, {"children"}},
        {"difference", OperatorKind::Difference, {"children"}},
        {"transform", OperatorKind::Transform, {"child", "matrix", "translate", "rotate", "scale"}},
        {"ref", OperatorKind::Ref, {"name"}},
    };
    return table;
}

/// A parameters() visitor that lists the parameters' names.
struct KeyCollector {
    std::vector<const char*>& keys;

    void point(const char* name, const Vec3&) { keys.push_back(name); }
    void points(const char* name, std::initializer_list<Vec3*>) { keys.push_back(name); }
    void pointList(const char* name, const std::vector<Vec3>&, std::size_t) {
        keys.push_back(name);
    }
    void number(const char* name, Real) { keys.push_back(name); }
    void numbers(const char* name, const Real*, std::size_t) { keys.push_back(name); }
    void coefficients(const char* name, const Real*, std::size_t) { keys.push_back(name); }
    void terms(const char* name, const std::vector<PolynomialTerm>&) { keys.push_back(name); }
};

NodeKind skeletonKind(SkeletonType t) {
    NodeKind kind{skeletonName(t), NodeClass::Skeleton};
    kind.skeleton = t;
    KeyCollector collect{kind.keys};
    visitSkeletonType(t, [&](auto tag) {
        using S = typename decltype(tag)::type;
        S s{};
        S::parameters(s, collect);
    });
    kind.keys.insert(kind.keys.end(), std::begin(kSkeletalKeys), std::end(kSkeletalKeys));
    return kind;
}

NodeKind shapeKind(ShapeType t) {
    NodeKind kind{shapeName(t), NodeClass::Shape};
    kind.shape = t;
    ImplicitShape s;
    s.type = t;
    KeyCollector collect{kind.keys};
    ImplicitShape::parameters(s, collect);
    return kind;
}

std::vector<NodeKind> makeNodeKinds() {
    std::vector<NodeKind> kinds;
    for (std::size_t i = 0; i < kSkeletonTypeCount; ++i)
        kinds.push_back(skeletonKind(static_cast<SkeletonType>(i)));
    for (std::size_t i = 0; i < kShapeTypeCount; ++i)
        kinds.push_back(shapeKind(static_cast<ShapeType>(i)));
    NodeKind particles{"particles", NodeClass::Particles};
    particles.keys = {"positions", "file",    "format",          "radius",
                      "strength",  "kernel",  "exponent",        "blobbiness",
                      "weights",   "particle_radius", "smoothing_length"};
    kinds.push_back(std::move(particles));
    for (const OperatorName& o : operatorNames()) {
        NodeKind kind{o.name, NodeClass::Operator};
        kind.op = o.op;
        kind.keys = o.keys;
        kinds.push_back(std::move(kind));
    }
    return kinds;
}

}  // namespace

const std::vector<NodeKind>& nodeKinds() {
    static const std::vector<NodeKind> kinds = makeNodeKinds();
    return kinds;
}

const NodeKind& kindOf(const JsonInput& in, const json& obj, const Where& w) {
    const std::string& name = in.string(in.require(obj, w, "type"), w.key("type"));
    const std::vector<NodeKind>& kinds = nodeKinds();
    SkeletonType skeleton;
    if (skeletonTypeFromName(name, skeleton)) return kinds[static_cast<std::size_t>(skeleton)];
    ShapeType shape;
    if (shapeTypeFromName(name, shape))
        return kinds[kSkeletonTypeCount + static_cast<std::size_t>(shape)];
    for (std::size_t i = kSkeletonTypeCount + kShapeTypeCount; i < kinds.size(); ++i) {
        if (name == kinds[i].name) return kinds[i];
    }
    std::vector<const char*> names;
    for (const NodeKind& kind : kinds) names.push_back(kind.name);
    in.fail(w.key("type"), "unknown node type \"" + name + "\"" + suggestion(name, names) +
                               "; expected one of " + joined(names));
}

}  // namespace blobtree::detail
