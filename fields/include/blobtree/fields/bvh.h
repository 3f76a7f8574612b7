#pragma once
/// @file bvh.h
/// A bounding volume hierarchy over boxes, shared by the compiled program (primitive
/// supports, instances) and the ray CSG plan (the children of a union): binary, nodes in depth
/// first order (a left child directly follows its parent), leaves holding ranges of a
/// permutation of the item indices.

#include <blobtree/fields/aabb.h>

#include <cstdint>
#include <vector>

namespace blobtree {

struct Bvh {
    struct Node {
        AABB box;
        std::uint32_t first = 0;  ///< leaf: first item; inner: index of the right child
        std::uint32_t count = 0;  ///< leaf: item count; inner: 0 (left child follows the node)
    };
    std::vector<Node> nodes;
    std::vector<std::uint32_t> items;  ///< permutation of item indices

    /// Over @p boxes (item i is boxes[i]), at most @p leafSize items per leaf.
    void build(const std::vector<AABB>& boxes, int leafSize);
    bool empty() const { return nodes.empty(); }
    /// Calls f(item) for each item whose box contains p.
    template <typename F>
    void forEachContaining(const Vec3& p, F&& f) const;
    /// Calls f(item) for each item whose box overlaps b.
    template <typename F>
    void forEachOverlapping(const AABB& b, F&& f) const;
};

/// Depth-first walk of the nodes whose box passes @p test, calling @p leaf(index) on each
/// such leaf node, in depth-first order.
template <typename Test, typename Leaf>
void bvhWalkLeaves(const Bvh& bvh, Test&& test, Leaf&& leaf) {
    if (bvh.nodes.empty()) return;
    std::uint32_t stack[64];
    int sp = 0;
    std::uint32_t n = 0;
    for (;;) {
        const Bvh::Node& node = bvh.nodes[n];
        if (test(node.box)) {
            if (node.count > 0) {
                leaf(n);
            } else {
                stack[sp++] = node.first;
                n = n + 1;
                continue;
            }
        }
        if (sp == 0) break;
        n = stack[--sp];
    }
}

/// Depth-first walk of the nodes whose box passes @p test, calling @p f on their items.
template <typename Test, typename F>
void bvhWalk(const Bvh& bvh, Test&& test, F&& f) {
    bvhWalkLeaves(bvh, test, [&](std::uint32_t n) {
        const Bvh::Node& node = bvh.nodes[n];
        for (std::uint32_t i = 0; i < node.count; ++i) f(bvh.items[node.first + i]);
    });
}

template <typename F>
void Bvh::forEachContaining(const Vec3& p, F&& f) const {
    bvhWalk(*this, [&p](const AABB& b) { return b.contains(p); }, f);
}

template <typename F>
void Bvh::forEachOverlapping(const AABB& b, F&& f) const {
    bvhWalk(*this, [&b](const AABB& box) { return box.overlaps(b); }, f);
}

}  // namespace blobtree
