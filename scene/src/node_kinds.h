#pragma once
/// @file node_kinds.h
/// Internal: the node kinds a scene's "type" names and the keys each allows. The leaves come
/// from the list of leaf kinds (fields/leaf_kinds.h) and their parameters(); the operators and
/// ref from a table of their own.

#include <cstdint>
#include <string_view>
#include <vector>

#include "json_input.h"

namespace blobtree::detail {

/// What a node kind is: a skeletal primitive, an implicit shape, or an inner node.
enum class NodeClass : std::uint8_t { Skeleton, Shape, Particles, Operator };

/// The inner node kinds: the operators, and a ref to a definition.
enum class OperatorKind : std::uint8_t { Sum, Max, Min, Difference, Transform, Ref };

struct NodeKind {
    NodeKind(const char* n, NodeClass c) : name(n), nodeClass(c) {}

    const char* name;  ///< the scene's "type"
    NodeClass nodeClass;
    SkeletonType skeleton = SkeletonType::Point;  ///< of NodeClass::Skeleton
    ShapeType shape = ShapeType::Sphere;          ///< of NodeClass::Shape
    OperatorKind op = OperatorKind::Sum;          ///< of NodeClass::Operator
    /// The keys besides "type", in the order the messages list them: a leaf's parameters
    /// (a skeletal primitive's followed by the radius and kernel keys).
    std::vector<const char*> keys;
};

/// Every node kind: the skeletons in SkeletonType order, then the shapes in ShapeType order
/// (so a leaf's kind is at its type's index), then the particle set, then the operators (with
/// their aliases) and ref.
const std::vector<NodeKind>& nodeKinds();

/// The kind of node @p obj from its "type"; refuses a missing or unknown type.
const NodeKind& kindOf(const JsonInput& in, const json& obj, const Where& w);

}  // namespace blobtree::detail
