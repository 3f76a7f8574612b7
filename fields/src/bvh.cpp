#include <blobtree/fields/bvh.h>

#include <algorithm>
#include <numeric>

namespace blobtree {

/// Top-down build by median split of box centres along the widest axis of the centres'
/// bounds. Each split halves the range, so the depth stays below 64 for any input size.
/// Nodes are laid out depth first: a left child directly follows its parent.
void Bvh::build(const std::vector<AABB>& boxes, int leafSize) {
    nodes.clear();
    items.resize(boxes.size());
    std::iota(items.begin(), items.end(), 0u);
    if (boxes.empty()) return;
    leafSize = std::max(1, leafSize);
    constexpr std::uint32_t kNone = ~0u;
    struct Task {
        std::uint32_t begin, end, patchParent;
    };
    std::vector<Task> stack;
    stack.push_back({0, std::uint32_t(boxes.size()), kNone});
    while (!stack.empty()) {
        Task t = stack.back();
        stack.pop_back();
        std::uint32_t idx = std::uint32_t(nodes.size());
        nodes.emplace_back();
        if (t.patchParent != kNone) nodes[t.patchParent].first = idx;
        // Bound the items and their centres
        AABB box, centres;
        for (std::uint32_t i = t.begin; i < t.end; ++i) {
            box.extend(boxes[items[i]]);
            centres.extend(boxes[items[i]].center());
        }
        nodes[idx].box = box;
        std::uint32_t n = t.end - t.begin;
        Vec3 ext = centres.extent();
        if (n <= std::uint32_t(leafSize) || !(ext.maxCoeff() > 0)) {
            nodes[idx].first = t.begin;
            nodes[idx].count = n;
            continue;
        }
        // Split at the median centre along the widest axis
        int axis = 0;
        if (ext.y() > ext[axis]) axis = 1;
        if (ext.z() > ext[axis]) axis = 2;
        std::uint32_t mid = t.begin + n / 2;
        std::nth_element(items.begin() + t.begin, items.begin() + mid, items.begin() + t.end,
                         [&](std::uint32_t a, std::uint32_t b) {
                             return boxes[a].center()[axis] < boxes[b].center()[axis];
                         });
        nodes[idx].count = 0;
        stack.push_back({mid, t.end, idx});
        stack.push_back({t.begin, mid, kNone});
    }
}

}  // namespace blobtree
