#pragma once
/// @file leaf_reader.h
/// Internal: reading a leaf node (a skeletal primitive or an implicit shape) through its
/// kind's parameters(), and building it.

#include "json_input.h"
#include "node_kinds.h"

namespace blobtree::detail {

/// The leaf @p obj of @p kind (a skeleton or shape kind; its keys already checked), read
/// and built; a refusal names the path of the offending value below @p w.
Tree readLeaf(const JsonInput& in, const NodeKind& kind, const json& obj, const Where& w);

}  // namespace blobtree::detail
