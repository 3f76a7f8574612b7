#pragma once
/// @file errors.h
/// Exceptions of the sampling, meshing and verification functions, and the progress callback
/// they share. Bad option values (a voxel size <= 0, a band narrower than one voxel) throw
/// blobtree::InvalidArgument (tree.h) naming the option.

#include <functional>
#include <stdexcept>
#include <string>

namespace blobtree {

/// A file could not be read or written. what() names the path and the reason.
class IoError : public std::runtime_error {
public:
    IoError(std::string path, const std::string& what)
        : std::runtime_error(what), m_path(std::move(path)) {}
    const std::string& path() const { return m_path; }

private:
    std::string m_path;
};

/// The request would exceed a documented limit (blocks, voxels, memory, index range). Thrown
/// before the memory is allocated; what() says what was asked, the limit, and which option
/// to change.
class ResourceLimitError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The progress callback asked to stop.
class CancelledError : public std::runtime_error {
public:
    CancelledError() : std::runtime_error("cancelled") {}
};

/// Progress of a long operation. @p stage names the phase ("select", "sample", "vertices",
/// "triangles", "project", "rays"), @p fraction in [0, 1] is how much of it is done. Calls
/// come from worker threads but never at the same time (they are serialised), at most about
/// 100 per stage, the last one of each stage with fraction 1. Return false to cancel: the
/// operation then stops at the next block and throws CancelledError.
using ProgressCallback = std::function<bool(const char* stage, double fraction)>;

}  // namespace blobtree
