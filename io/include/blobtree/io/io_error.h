#pragma once
/// @file io_error.h
/// The error of a file that could not be read or written.

#include <blobtree/fields/error.h>

#include <string>
#include <utility>

namespace blobtree {

/// A file could not be read or written (bad input: the path or its directory is wrong, the
/// disk refused). what() names the path and the reason; reason() is the part after the path.
class IoError : public Error {
  public:
    /// @p what is the whole message; @p reason what went wrong without the path (empty: what).
    IoError(std::string path, const std::string& what, std::string reason = {})
        : Error(ErrorKind::BadInput, what),
          m_path(std::move(path)),
          m_reason(reason.empty() ? what : std::move(reason)) {}
    const std::string& path() const { return m_path; }
    const std::string& reason() const { return m_reason; }

  private:
    std::string m_path;
    std::string m_reason;
};

}  // namespace blobtree
