#pragma once
/// @file error.h
/// The one error base of blobtree. Every exception the library throws for a reason the caller
/// can act on derives from Error and carries its kind: bad input (a malformed scene or file, an
/// invalid argument, an unwritable path, a resource limit) or an internal failure. The command
/// line maps the kind to its exit status (2 and 1) in one place.

#include <stdexcept>
#include <string>
#include <utility>

namespace blobtree {

/// What an error means for the caller; the values are the command line's exit statuses.
enum class ErrorKind : int {
    Internal = 1,  ///< a failure of blobtree itself (a bug, or a resource the system refused)
    BadInput = 2,  ///< the input, the arguments or the environment are wrong: fix them and retry
};

class Error : public std::runtime_error {
public:
    Error(ErrorKind kind, const std::string& what) : std::runtime_error(what), m_kind(kind) {}
    ErrorKind kind() const { return m_kind; }
    /// The exit status of the command line for this error.
    int exitStatus() const { return static_cast<int>(m_kind); }

private:
    ErrorKind m_kind;
};

/// An invalid argument of a builder or an option. @c field names the offending parameter as
/// the scene format spells it ("radius", "vertices[2]", "children"), so a loader can prefix its
/// own path.
class InvalidArgument : public Error {
public:
    InvalidArgument(std::string field, const std::string& what)
        : Error(ErrorKind::BadInput, what), m_field(std::move(field)) {}
    const std::string& field() const { return m_field; }
    /// "field: what", or just what without a field.
    std::string message() const { return m_field.empty() ? what() : m_field + ": " + what(); }

private:
    std::string m_field;
};

}  // namespace blobtree
