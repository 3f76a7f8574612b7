#pragma once
/// @file errors.h
/// Exceptions of the sampling, meshing and verification functions, and the progress callback
/// they share. All derive from blobtree::Error (fields/error.h). Bad option values (a voxel
/// size <= 0, a band narrower than one voxel) throw blobtree::InvalidArgument naming the
/// option; files that cannot be read or written, blobtree::IoError (io/io_error.h).

#include <blobtree/fields/error.h>
#include <blobtree/io/io_error.h>

#include <functional>
#include <string>

namespace blobtree {

/// The request would exceed a documented limit (blocks, voxels, memory, index range). Thrown
/// before the memory is allocated; what() says what was asked, the limit, and which option
/// to change. Bad input: a coarser grid or a larger limit is the fix.
class ResourceLimitError : public Error {
public:
    explicit ResourceLimitError(const std::string& what) : Error(ErrorKind::BadInput, what) {}
};

/// The progress callback asked to stop. Of kind Internal: a caller that cancels expects it,
/// and any other caller (the command line never cancels) meets it only through a bug.
class CancelledError : public Error {
public:
    CancelledError() : Error(ErrorKind::Internal, "cancelled") {}
};

/// Progress of a long operation. @p stage names the phase ("select", "sample", "vertices",
/// "triangles", "project", "rays"), @p fraction in [0, 1] is how much of it is done. Calls
/// come from worker threads but never at the same time (they are serialised), at most about
/// 100 per stage, the last one of each stage with fraction 1. Return false to cancel: the
/// operation then stops at the next block and throws CancelledError.
using ProgressCallback = std::function<bool(const char* stage, double fraction)>;

}  // namespace blobtree
