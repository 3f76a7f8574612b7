#pragma once
/// @file json_document.h
/// Internal: strict JSON parsing into an nlohmann DOM through the SAX interface (iterative,
/// duplicate keys refused, nesting bounded), and JSON path formatting.

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace blobtree::detail {

/// One step of a JSON path: an object key (index < 0) or an array index.
struct PathStep {
    std::string_view key;
    std::int64_t index = -1;
};

/// Formats steps as "root.children[3].radius". Keys that are not identifiers are written
/// ["quoted"]. Paths longer than 48 steps keep the first and last 20 and write the number of
/// steps left out in between ("root.child.<99960 more>.child.radius").
std::string formatPath(const std::vector<PathStep>& steps);

/// Why parsing failed: the JSON path reached and what is wrong (with line and column).
struct JsonParseFailure {
    std::string path;
    std::string reason;
};

/// Parses @p text (strict JSON, one value, no comments) into @p out. Refuses duplicate keys
/// and nesting deeper than @p maxNesting arrays and objects. Never recurses on the depth.
/// @return false with @p failure filled on error.
bool parseJsonDocument(const std::string& text, std::size_t maxNesting, nlohmann::json& out,
                       JsonParseFailure& failure);

/// Name of a JSON value's type for messages ("number", "string", "array", ...).
const char* jsonTypeName(const nlohmann::json& v);

/// A short rendering of a scalar value for messages (strings quoted and cut at 40 chars).
std::string describeValue(const nlohmann::json& v);

}  // namespace blobtree::detail
