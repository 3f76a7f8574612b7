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

    template <typename... Rest>
    void point(const char* name, Rest&&...) {
        keys.push_back(name);
    }
    template <typename P>
    void points(const char* name, std::initializer_list<P>) {
        keys.push_back(name);
    }
    template <typename... Rest>
    void pointList(const char* name, Rest&&...) {
        keys.push_back(name);
    }
    template <typename... Rest>
    void number(const char* name, Rest&&...) {
        keys.push_back(name);
    }
    template <typename... Rest>
    void numbers(const char* name, Rest&&...) {
        keys.push_back(name);
    }
    template <typename... Rest>
    void terms(const char* name, Rest&&...) {
        keys.push_back(name);
    }
};

NodeKind skeletonKind(SkeletonType t) {
    NodeKind kind;
    kind.name = skeletonName(t);
    kind.nodeClass = NodeClass::Skeleton;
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
    NodeKind kind;
    kind.name = shapeName(t);
    kind.nodeClass = NodeClass::Shape;
    kind.shape = t;
    KeyCollector collect{kind.keys};
    ImplicitShape s;
    s.type = t;
    ImplicitShape::parameters(s, collect);
    return kind;
}

std::vector<NodeKind> makeNodeKinds() {
    std::vector<NodeKind> kinds;
    for (std::size_t i = 0; i < kSkeletonTypeCount; ++i)
        kinds.push_back(skeletonKind(static_cast<SkeletonType>(i)));
    for (std::size_t i = 0; i < kShapeTypeCount; ++i)
        kinds.push_back(shapeKind(static_cast<ShapeType>(i)));
    for (const OperatorName& o : operatorNames()) {
        NodeKind kind;
        kind.name = o.name;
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
