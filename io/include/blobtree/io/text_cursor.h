#pragma once
/// @file text_cursor.h
/// What the file readers (mesh files, particle files) share for reading text: a cursor that
/// counts lines and parses numbers with std::from_chars, and the IoError "NAME: REASON".

#include <blobtree/io/io_error.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace blobtree {

/// Whether this machine stores numbers little-endian first.
constexpr bool kLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

/// Throws IoError "NAME: REASON" (the reason names the line or byte offset).
[[noreturn]] inline void throwFileError(const std::string& name, const std::string& reason) {
    throw IoError(name, name + ": " + reason, reason);
}

inline bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
inline bool isSpace(char c) { return isBlank(c) || c == '\n'; }

inline bool equalsIgnoringCase(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
        if (std::tolower(static_cast<unsigned char>(a[i])) !=
            std::tolower(static_cast<unsigned char>(b[i]))) {
            return false;
        }
    }
    return true;
}

/// A cursor over text that counts lines. Tokens are runs of characters other than white
/// space; numbers are std::from_chars' (after an optional '+') and must end at white space,
/// the end of the data or, where the caller allows it, a '/'.
class TextCursor {
  public:
    TextCursor(std::string_view data, const std::string& name, std::size_t pos = 0,
               std::size_t line = 1)
        : m_data(data), m_name(name), m_pos(pos), m_line(line) {}

    std::size_t position() const { return m_pos; }
    std::size_t line() const { return m_line; }
    std::size_t remaining() const { return m_data.size() - m_pos; }
    bool atEnd() const { return m_pos >= m_data.size(); }
    char peek() const { return atEnd() ? '\0' : m_data[m_pos]; }
    void skip() { ++m_pos; }
    /// '#' starts a comment that runs to the end of its line.
    void setComments(bool on) { m_comments = on; }

    /// Skips spaces and tabs (not line ends).
    void skipBlanks() {
        while (m_pos < m_data.size() && isBlank(m_data[m_pos])) ++m_pos;
    }
    /// Skips white space, line ends (counted) and comments.
    void skipSpace() {
        while (m_pos < m_data.size()) {
            char c = m_data[m_pos];
            if (c == '\n') {
                ++m_line;
            } else if (m_comments && c == '#') {
                while (m_pos < m_data.size() && m_data[m_pos] != '\n') ++m_pos;
                continue;
            } else if (!isBlank(c)) {
                return;
            }
            ++m_pos;
        }
    }
    /// The current line has no more tokens.
    bool atLineEnd() {
        skipBlanks();
        return atEnd() || m_data[m_pos] == '\n' || (m_comments && m_data[m_pos] == '#');
    }
    /// Moves past the end of the current line.
    void nextLine() {
        while (m_pos < m_data.size() && m_data[m_pos] != '\n') ++m_pos;
        if (m_pos < m_data.size()) {
            ++m_pos;
            ++m_line;
        }
    }
    /// The token at the cursor on the current line (empty at its end).
    std::string_view wordOnLine() {
        if (atLineEnd()) return {};
        std::size_t start = m_pos;
        while (m_pos < m_data.size() && !isSpace(m_data[m_pos])) ++m_pos;
        return m_data.substr(start, m_pos - start);
    }
    /// The next token, across lines (empty at the end).
    std::string_view word() {
        skipSpace();
        return wordOnLine();
    }

    /// A finite number, on the current line (@p sameLine) or anywhere after the cursor,
    /// rounded once to @p T.
    template <typename T = double>
    double real(const char* what, bool sameLine = true) {
        start(what, sameLine);
        const char* first = m_data.data() + m_pos;
        const char* last = m_data.data() + m_data.size();
        if (*first == '+') ++first;
        T v = 0;
        std::from_chars_result r = std::from_chars(first, last, v);
        if (r.ec != std::errc() || !std::isfinite(v) || (r.ptr != last && !isSpace(*r.ptr)))
            error(std::string(what) + " '" + token() + "' is not a finite number");
        m_pos = std::size_t(r.ptr - m_data.data());
        return v;
    }
    /// An integer, on the current line (@p sameLine) or anywhere after the cursor; a '/' may
    /// follow it if @p slash.
    long long integer(const char* what, bool sameLine = true, bool slash = false) {
        start(what, sameLine);
        const char* first = m_data.data() + m_pos;
        const char* last = m_data.data() + m_data.size();
        if (*first == '+') ++first;
        long long v = 0;
        std::from_chars_result r = std::from_chars(first, last, v);
        if (r.ec != std::errc() || (r.ptr != last && !isSpace(*r.ptr) && !(slash && *r.ptr == '/')))
            error(std::string(what) + " '" + token() + "' is not an integer");
        m_pos = std::size_t(r.ptr - m_data.data());
        return v;
    }
    /// A count in [0, @p limit] (@p limit: how many items the bytes left can hold at most).
    std::uint64_t count(const char* what, std::uint64_t limit, bool sameLine = true) {
        long long v = integer(what, sameLine);
        if (v < 0) error(std::string(what) + " " + std::to_string(v) + " is negative");
        if (std::uint64_t(v) > limit)
            error(std::string(what) + " " + std::to_string(v) + " is more than the file holds");
        return std::uint64_t(v);
    }

    [[noreturn]] void error(const std::string& reason) const {
        throwFileError(m_name, "line " + std::to_string(m_line) + ": " + reason);
    }

  private:
    void start(const char* what, bool sameLine) {
        if (sameLine) {
            if (atLineEnd()) error(std::string("expected ") + what);
        } else {
            skipSpace();
            if (atEnd()) error(std::string("expected ") + what + ", found the end of the file");
        }
    }
    /// The token at the cursor, at most 40 characters, for messages.
    std::string token() const {
        std::size_t end = m_pos;
        while (end < m_data.size() && !isSpace(m_data[end]) && end - m_pos < 40) ++end;
        return std::string(m_data.substr(m_pos, end - m_pos));
    }

    std::string_view m_data;
    const std::string& m_name;
    std::size_t m_pos;
    std::size_t m_line;
    bool m_comments = false;
};

}  // namespace blobtree
