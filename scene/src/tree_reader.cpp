#include "tree_reader.h"

#include <algorithm>
#include <limits>

#include "leaf_reader.h"
#include "transform_reader.h"

namespace blobtree::detail {

namespace {

std::uint64_t saturatingAdd(std::uint64_t a, std::uint64_t b) {
    std::uint64_t s = a + b;
    return s < a ? std::numeric_limits<std::uint64_t>::max() : s;
}

}  // namespace

std::vector<std::pair<std::string, Tree>> TreeReader::readDefinitions(const json& defs,
                                                                      const Where& w) {
    m_in.object(defs, w, "an object {name: node}");
    std::int64_t defsSegment = m_in.addSegment(-1, "definitions", -1);
    m_definitions.reserve(defs.size());
    for (json::const_iterator it = defs.begin(); it != defs.end(); ++it) {
        Definition d;
        d.name = it.key();
        d.value = &*it;
        d.segment = m_in.addSegment(defsSegment, d.name, -1);
        m_definitionIndex.emplace(d.name, m_definitions.size());
        m_definitions.push_back(d);
    }
    std::vector<Frame> stack;
    for (std::size_t i = 0; i < m_definitions.size(); ++i) {
        if (m_definitions[i].color != Color::White) continue;
        scheduleDefinition(i, false, stack);
        run(stack);
    }
    std::vector<std::pair<std::string, Tree>> out;
    for (const Definition& d : m_definitions) out.emplace_back(std::string(d.name), d.built.tree);
    return out;
}

Tree TreeReader::readRoot(const json& root) {
    std::vector<Frame> stack;
    Frame rootFrame;
    rootFrame.value = &root;
    rootFrame.segment = m_in.addSegment(-1, "root", -1);
    stack.push_back(rootFrame);
    run(stack);
    Tree tree = std::move(m_results.back().tree);
    m_results.clear();
    return tree;
}

/// Runs the frames on @p stack to completion.
void TreeReader::run(std::vector<Frame>& stack) {
    while (!stack.empty()) {
        Frame f = stack.back();
        stack.pop_back();
        switch (f.step) {
            case Frame::Step::Visit:
                visit(f, stack);
                break;
            case Frame::Step::Finish:
                finish(f);
                break;
            case Frame::Step::FinishDefinition:
                finishDefinition(f);
                break;
        }
    }
}

/// Visits a node: leaves are built at once, operators schedule their children.
void TreeReader::visit(const Frame& f, std::vector<Frame>& stack) {
    Where w{f.segment};
    const json& obj = m_in.object(*f.value, w, "a node object {\"type\": ...}");
    countNode(w);
    const NodeKind& kind = kindOf(m_in, obj, w);
    m_in.checkKeys(obj, w, kind.keys, std::string("\"") + kind.name + "\"", true);
    if (kind.nodeClass != NodeClass::Operator) {
        pushLeaf(readLeaf(m_in, kind, obj, w));
        return;
    }
    if (kind.op == OperatorKind::Ref) {
        visitRef(obj, w, stack);
        return;
    }
    Frame finish = f;
    finish.step = Frame::Step::Finish;
    finish.op = kind.op;
    finish.base = m_results.size();
    if (kind.op == OperatorKind::Transform) {
        visitTransform(finish, obj, w, stack);
    } else {
        visitChildren(finish, obj, w, stack);
    }
}

void TreeReader::countNode(const Where& w) {
    if (++m_nodeCount > m_in.limits().maxNodes) {
        m_in.fail(w, "more than " + std::to_string(m_in.limits().maxNodes) + " nodes in the file");
    }
}

void TreeReader::pushLeaf(Tree tree) {
    Built b;
    b.tree = std::move(tree);
    b.leaves = b.nodes = b.depth = 1;
    m_results.push_back(std::move(b));
}

void TreeReader::visitTransform(const Frame& finish, const json& obj, const Where& w,
                                std::vector<Frame>& stack) {
    readTransform(m_in, obj, w);  // validate the parameters before descending
    stack.push_back(finish);
    Frame child;
    child.value = &m_in.require(obj, w, "child");
    child.segment = m_in.addSegment(finish.segment, "child", -1);
    stack.push_back(child);
}

void TreeReader::visitChildren(const Frame& finish, const json& obj, const Where& w,
                               std::vector<Frame>& stack) {
    const json& children = m_in.require(obj, w, "children");
    Where wc = w.key("children");
    m_in.array(children, wc, "an array of nodes");
    if (finish.op == OperatorKind::Difference && children.size() != 2) {
        m_in.fail(wc, "difference takes exactly 2 children [A, B], got " +
                          std::to_string(children.size()));
    }
    stack.push_back(finish);
    for (std::size_t i = children.size(); i-- > 0;) {
        Frame child;
        child.value = &children[i];
        child.segment = m_in.addSegment(finish.segment, "children", static_cast<std::int64_t>(i));
        stack.push_back(child);
    }
}

void TreeReader::visitRef(const json& obj, const Where& w, std::vector<Frame>& stack) {
    const std::string& name = m_in.string(m_in.require(obj, w, "name"), w.key("name"));
    auto it = m_definitionIndex.find(name);
    if (it == m_definitionIndex.end()) {
        std::vector<std::string> names;
        for (const Definition& d : m_definitions) names.emplace_back(d.name);
        m_in.fail(w.key("name"), "unknown definition \"" + name + "\"" + suggestion(name, names));
    }
    Definition& def = m_definitions[it->second];
    if (def.color == Color::Black) {
        m_results.push_back(def.built);
        return;
    }
    if (def.color == Color::Grey) failCycle(it->second, w);
    scheduleDefinition(it->second, true, stack);
}

/// Refuses the ref at @p w to the grey definition @p index: the grey definitions form the
/// current chain, and the cycle starts at this one.
void TreeReader::failCycle(std::size_t index, const Where& w) const {
    std::string cycle;
    auto start = std::find(m_greyChain.begin(), m_greyChain.end(), index);
    for (auto c = start; c != m_greyChain.end(); ++c) {
        cycle += std::string(m_definitions[*c].name) + " -> ";
    }
    cycle += std::string(m_definitions[index].name);
    m_in.fail(w.key("name"), "cyclic reference: " + cycle);
}

void TreeReader::scheduleDefinition(std::size_t index, bool pushResult, std::vector<Frame>& stack) {
    Definition& def = m_definitions[index];
    def.color = Color::Grey;
    m_greyChain.push_back(index);
    Frame finish;
    finish.step = Frame::Step::FinishDefinition;
    finish.index = index;
    finish.pushResult = pushResult;
    finish.segment = def.segment;
    stack.push_back(finish);
    Frame body;
    body.value = def.value;
    body.segment = def.segment;
    stack.push_back(body);
}

/// Builds an operator from its children's results.
void TreeReader::finish(const Frame& f) {
    Where w{f.segment};
    Built b;
    b.nodes = 1;
    std::vector<Tree> children;
    children.reserve(m_results.size() - f.base);
    for (std::size_t i = f.base; i < m_results.size(); ++i) {
        Built& c = m_results[i];
        b.leaves = saturatingAdd(b.leaves, c.leaves);
        b.nodes = saturatingAdd(b.nodes, c.nodes);
        b.depth = std::max(b.depth, c.depth);
        children.push_back(std::move(c.tree));
    }
    b.depth += 1;
    m_results.resize(f.base);
    checkLimits(b, w);
    b.tree = m_in.built(w, [&] { return buildOperator(f, std::move(children), w); });
    m_results.push_back(std::move(b));
}

Tree TreeReader::buildOperator(const Frame& f, std::vector<Tree> children, const Where& w) const {
    switch (f.op) {
        case OperatorKind::Sum:
            return sum(std::move(children));
        case OperatorKind::Max:
            return max(std::move(children));
        case OperatorKind::Min:
            return min(std::move(children));
        case OperatorKind::Difference:
            return difference(children[0], children[1]);
        case OperatorKind::Transform:
            return transform(children[0], readTransform(m_in, *f.value, w));
        case OperatorKind::Ref:
            break;
    }
    m_in.fail(w, "internal: not an operator");
}

void TreeReader::finishDefinition(const Frame& f) {
    Definition& def = m_definitions[f.index];
    Built b = std::move(m_results.back());
    m_results.pop_back();
    // A definition that is itself a ref stays the very node it names
    if (b.tree.node().name.empty()) b.tree = b.tree.named(std::string(def.name));
    def.built = b;
    def.color = Color::Black;
    m_greyChain.pop_back();
    if (f.pushResult) m_results.push_back(std::move(b));
}

void TreeReader::checkLimits(const Built& b, const Where& w) const {
    const SceneLimits& limits = m_in.limits();
    if (b.depth > limits.maxDepth) {
        m_in.fail(w, "nesting deeper than the limit of " + std::to_string(limits.maxDepth) +
                         " levels (refs followed)");
    }
    if (b.leaves > limits.maxExpandedLeaves) {
        m_in.fail(w, "expands to more than " + std::to_string(limits.maxExpandedLeaves) +
                         " leaves (each use of a definition counts)");
    }
    if (b.nodes > limits.maxExpandedNodes) {
        m_in.fail(w, "expands to more than " + std::to_string(limits.maxExpandedNodes) +
                         " nodes (each use of a definition counts)");
    }
}

}  // namespace blobtree::detail
