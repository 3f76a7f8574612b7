#include "json_document.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace blobtree::detail {

namespace {

bool isIdentifier(std::string_view s) {
    if (s.empty()) return false;
    auto alpha = [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    };
    if (!alpha(s[0])) return false;
    for (char c : s) {
        if (!alpha(c) && !(c >= '0' && c <= '9')) return false;
    }
    return true;
}

/// JSON string literal of @p s (control characters escaped, bytes >= 0x80 kept).
std::string jsonQuoted(std::string_view s) {
    std::string out = "\"";
    for (char ch : s) {
        unsigned char c = static_cast<unsigned char>(ch);
        if (c == '"' || c == '\\') {
            out += '\\';
            out += ch;
        } else if (c < 0x20) {
            static const char* hex = "0123456789abcdef";
            out += "\\u00";
            out += hex[c >> 4];
            out += hex[c & 15];
        } else {
            out += ch;
        }
    }
    out += '"';
    return out;
}

void appendStep(std::string& out, const PathStep& step) {
    if (step.index >= 0) {
        out += '[';
        out += std::to_string(step.index);
        out += ']';
    } else if (isIdentifier(step.key)) {
        if (!out.empty()) out += '.';
        out.append(step.key.data(), step.key.size());
    } else {
        out += '[';
        out += jsonQuoted(step.key);
        out += ']';
    }
}

/// Builds an nlohmann DOM from SAX events with an explicit stack, tracking the JSON path.
class DomBuilder {
  public:
    using json = nlohmann::json;

    DomBuilder(const std::string& text, std::size_t maxNesting, json& root)
        : m_text(text), m_maxNesting(maxNesting), m_root(root) {}

    bool null() { return addValue(json(nullptr)); }
    bool boolean(bool v) { return addValue(json(v)); }
    bool number_integer(json::number_integer_t v) { return addValue(json(v)); }
    bool number_unsigned(json::number_unsigned_t v) { return addValue(json(v)); }
    bool number_float(json::number_float_t v, const json::string_t& s) {
        if (!std::isfinite(v)) return fail("number " + s + " is not finite");
        return addValue(json(v));
    }
    bool string(json::string_t& v) { return addValue(json(std::move(v))); }
    bool binary(json::binary_t&) { return fail("binary values are not JSON"); }

    bool start_object(std::size_t) {
        if (!checkNesting()) return false;
        json* slot = nullptr;
        if (!addSlot(json(json::value_t::object), slot)) return false;
        return push(slot, false);
    }
    bool key(json::string_t& k) {
        Level& top = m_stack.back();
        if (top.value->contains(k)) {
            top.key = k;
            return fail("duplicate key");
        }
        top.key = k;
        top.slot = &(*top.value)[k];
        return true;
    }
    bool end_object() {
        m_stack.pop_back();
        return true;
    }
    bool start_array(std::size_t) {
        if (!checkNesting()) return false;
        json* slot = nullptr;
        if (!addSlot(json(json::value_t::array), slot)) return false;
        return push(slot, true);
    }
    bool end_array() {
        m_stack.pop_back();
        return true;
    }
    bool parse_error(std::size_t position, const std::string&,
                     const nlohmann::json::exception& ex) {
        // Strip nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 2: "
        std::string msg = ex.what();
        std::size_t close = msg.find("] ");
        if (msg.rfind("[json.exception.", 0) == 0 && close != std::string::npos) {
            msg = msg.substr(close + 2);
        }
        if (msg.rfind("parse error", 0) == 0) {
            std::size_t colon = msg.find(": ");
            if (colon != std::string::npos) msg = msg.substr(colon + 2);
        }
        // Line and column (1-based) of the byte where the error was found
        std::size_t end = std::min(position, m_text.size());
        std::size_t line = 1, lineStart = 0;
        for (std::size_t i = 0; i < end; ++i) {
            if (m_text[i] == '\n') {
                ++line;
                lineStart = i + 1;
            }
        }
        std::size_t column = std::max<std::size_t>(1, end - lineStart);
        return fail(msg + " (line " + std::to_string(line) + ", column " + std::to_string(column) +
                    ")");
    }

    const JsonParseFailure& failure() const { return m_failure; }

  private:
    struct Level {
        json* value = nullptr;  ///< the object or array being filled
        bool isArray = false;
        std::string key;       ///< object: the current key
        json* slot = nullptr;  ///< object: where the current key's value goes
    };

    bool checkNesting() {
        if (m_stack.size() < m_maxNesting) return true;
        return fail("nesting deeper than " + std::to_string(m_maxNesting) + " arrays and objects");
    }

    bool push(json* container, bool isArray) {
        Level level;
        level.value = container;
        level.isArray = isArray;
        m_stack.push_back(std::move(level));
        return true;
    }

    bool addSlot(json&& v, json*& slot) {
        if (m_stack.empty()) {
            if (m_haveRoot) return fail("more than one value in the document");
            m_haveRoot = true;
            m_root = std::move(v);
            slot = &m_root;
            return true;
        }
        Level& top = m_stack.back();
        if (top.isArray) {
            top.value->push_back(std::move(v));
            slot = &top.value->back();
        } else {
            *top.slot = std::move(v);
            slot = top.slot;
        }
        return true;
    }

    bool addValue(json&& v) {
        json* slot = nullptr;
        return addSlot(std::move(v), slot);
    }

    bool fail(std::string reason) {
        // The path of the value being read. An array's element in progress is its last one,
        // except in the innermost array, where the failing element has not been added yet.
        std::vector<PathStep> steps;
        steps.reserve(m_stack.size());
        for (std::size_t i = 0; i < m_stack.size(); ++i) {
            const Level& level = m_stack[i];
            if (level.isArray) {
                std::int64_t n = static_cast<std::int64_t>(level.value->size());
                steps.push_back(PathStep{{}, i + 1 == m_stack.size() ? n : n - 1});
            } else if (level.slot != nullptr) {
                steps.push_back(PathStep{level.key, -1});
            }
        }
        m_failure.path = formatPath(steps);
        m_failure.reason = std::move(reason);
        return false;
    }

    const std::string& m_text;
    std::size_t m_maxNesting;
    json& m_root;
    bool m_haveRoot = false;
    std::vector<Level> m_stack;
    JsonParseFailure m_failure;
};

}  // namespace

std::string formatPath(const std::vector<PathStep>& steps) {
    constexpr std::size_t kKeep = 20;
    std::string out;
    if (steps.size() <= 2 * kKeep + 8) {
        for (const PathStep& s : steps) appendStep(out, s);
        return out;
    }
    for (std::size_t i = 0; i < kKeep; ++i) appendStep(out, steps[i]);
    out += ".<" + std::to_string(steps.size() - 2 * kKeep) + " more>";
    for (std::size_t i = steps.size() - kKeep; i < steps.size(); ++i) appendStep(out, steps[i]);
    return out;
}

bool parseJsonDocument(const std::string& text, std::size_t maxNesting, nlohmann::json& out,
                       JsonParseFailure& failure) {
    DomBuilder builder(text, maxNesting, out);
    bool ok = nlohmann::json::sax_parse(text.begin(), text.end(), &builder,
                                        nlohmann::json::input_format_t::json, true, false);
    if (!ok) failure = builder.failure();
    return ok;
}

const char* jsonTypeName(const nlohmann::json& v) {
    switch (v.type()) {
        case nlohmann::json::value_t::null:
            return "null";
        case nlohmann::json::value_t::boolean:
            return "boolean";
        case nlohmann::json::value_t::number_integer:
        case nlohmann::json::value_t::number_unsigned:
        case nlohmann::json::value_t::number_float:
            return "number";
        case nlohmann::json::value_t::string:
            return "string";
        case nlohmann::json::value_t::array:
            return "array";
        case nlohmann::json::value_t::object:
            return "object";
        default:
            return "value";
    }
}

std::string describeValue(const nlohmann::json& v) {
    if (v.is_string()) {
        const std::string& s = v.get_ref<const std::string&>();
        if (s.size() > 40) return "string " + jsonQuoted(s.substr(0, 40)) + "...";
        return "string " + jsonQuoted(s);
    }
    if (v.is_number() || v.is_boolean() || v.is_null()) {
        if (v.is_null()) return "null";
        return std::string(jsonTypeName(v)) + " " + v.dump();
    }
    if (v.is_array()) return "array of " + std::to_string(v.size());
    return jsonTypeName(v);
}

}  // namespace blobtree::detail
