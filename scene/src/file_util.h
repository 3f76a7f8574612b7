#pragma once
/// @file file_util.h
/// Internal: writing a file so that it is never left half written.

#include <string>

namespace blobtree::detail {

/// Writes @p data to a temporary file in @p path's directory and renames it to @p path.
/// Throws std::runtime_error with a one-line message naming @p path.
void writeFileAtomically(const std::string& path, const std::string& data);

}  // namespace blobtree::detail
