#pragma once
/// @file tree_reader.h
/// Internal: building a scene's trees from its node objects: definitions and refs (each
/// definition built once, cycles refused), post-order on an explicit stack (no recursion on
/// the depth of the document), and the loader's limits on depth and counts.

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "json_input.h"
#include "node_kinds.h"

namespace blobtree::detail {

class TreeReader {
  public:
    explicit TreeReader(JsonInput& in) : m_in(in) {}

    /// Builds the definitions @p defs (an object {name: node} at @p w, the top-level key
    /// "definitions"), each once; refs among them are resolved on demand. In file order.
    std::vector<std::pair<std::string, Tree>> readDefinitions(const json& defs, const Where& w);

    /// Builds the node @p root (the top-level key "root"); refs name the definitions read.
    Tree readRoot(const json& root);

  private:
    /// A node of the document: its tree and the sizes of its expansion.
    struct Built {
        Tree tree;
        std::uint64_t leaves = 0;  ///< leaves of the expanded tree
        std::uint64_t nodes = 0;   ///< nodes of the expanded tree
        std::uint64_t depth = 0;   ///< longest root-to-leaf path
    };

    /// White: not built yet; grey: being built (on the current chain of refs); black: built.
    enum class Color : std::uint8_t { White, Grey, Black };

    struct Definition {
        std::string_view name;
        const json* value = nullptr;
        std::int64_t segment = -1;
        Color color = Color::White;
        Built built;
    };

    struct Frame {
        enum class Step : std::uint8_t { Visit, Finish, FinishDefinition };
        Step step = Step::Visit;
        OperatorKind op = OperatorKind::Sum;  ///< Finish: the operator to build
        bool pushResult = true;               ///< FinishDefinition: also leave the result for a ref
        const json* value = nullptr;
        std::int64_t segment = -1;
        std::size_t index = 0;  ///< FinishDefinition: the definition
        std::size_t base = 0;   ///< Finish: size of the result stack before the children
    };

    void run(std::vector<Frame>& stack);
    void visit(const Frame& f, std::vector<Frame>& stack);
    void countNode(const Where& w);
    void pushLeaf(Tree tree);
    void visitTransform(const Frame& finish, const json& obj, const Where& w,
                        std::vector<Frame>& stack);
    void visitChildren(const Frame& finish, const json& obj, const Where& w,
                       std::vector<Frame>& stack);
    void visitRef(const json& obj, const Where& w, std::vector<Frame>& stack);
    [[noreturn]] void failCycle(std::size_t index, const Where& w) const;
    void scheduleDefinition(std::size_t index, bool pushResult, std::vector<Frame>& stack);
    void finish(const Frame& f);
    Tree buildOperator(const Frame& f, std::vector<Tree> children, const Where& w) const;
    void finishDefinition(const Frame& f);
    void checkLimits(const Built& b, const Where& w) const;

    JsonInput& m_in;
    std::vector<Definition> m_definitions;
    std::unordered_map<std::string_view, std::size_t> m_definitionIndex;
    std::vector<std::size_t> m_greyChain;
    std::vector<Built> m_results;
    std::uint64_t m_nodeCount = 0;
};

}  // namespace blobtree::detail
