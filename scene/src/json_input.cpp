#include "json_input.h"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace blobtree::detail {

std::string formatReal(Real v) {
    char buf[64];
    std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

std::size_t editDistance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1] ? 1 : 0)});
            diag = up;
        }
    }
    return row[b.size()];
}

// ---- paths and errors

std::int64_t JsonInput::addSegment(std::int64_t parent, std::string_view key, std::int64_t index) {
    m_segments.push_back(PathSegment{parent, key, index});
    return static_cast<std::int64_t>(m_segments.size()) - 1;
}

std::string JsonInput::pathOf(const Where& w) const {
    std::vector<PathStep> steps;
    for (std::int64_t s = w.segment; s >= 0; s = m_segments[static_cast<std::size_t>(s)].parent) {
        const PathSegment& seg = m_segments[static_cast<std::size_t>(s)];
        if (seg.index >= 0) steps.push_back(PathStep{{}, seg.index});
        if (!seg.key.empty()) steps.push_back(PathStep{seg.key, -1});
    }
    std::reverse(steps.begin(), steps.end());
    for (int i = 0; i < w.count; ++i) steps.push_back(w.extra[static_cast<std::size_t>(i)]);
    return formatPath(steps);
}

void JsonInput::fail(const Where& w, const std::string& reason) const {
    throw SceneError(m_file, pathOf(w), reason);
}

void JsonInput::failBuilder(const Where& w, const InvalidArgument& e) const {
    std::string path = pathOf(w);
    const std::string& field = e.field();
    if (!field.empty()) {
        if (field[0] != '[' && !path.empty()) path += '.';
        path += field;
    }
    throw SceneError(m_file, path, e.what());
}

// ---- objects

const json* JsonInput::find(const json& obj, const char* key) {
    json::const_iterator it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
}

const json& JsonInput::require(const json& obj, const Where& w, const char* key) const {
    const json* v = find(obj, key);
    if (!v) fail(w.key(key), "missing (required)");
    return *v;
}

const json& JsonInput::object(const json& v, const Where& w, const char* what) const {
    if (!v.is_object()) fail(w, std::string("must be ") + what + ", got " + describeValue(v));
    return v;
}

void JsonInput::checkKeys(const json& obj, const Where& w, const std::vector<const char*>& allowed,
                          const std::string& owner, bool withType) const {
    for (json::const_iterator it = obj.begin(); it != obj.end(); ++it) {
        const std::string& k = it.key();
        if (withType && k == "type") continue;
        bool ok =
            std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; });
        if (ok) continue;
        std::vector<const char*> all;
        if (withType) all.push_back("type");
        all.insert(all.end(), allowed.begin(), allowed.end());
        fail(w.key(k),
             "unknown key for " + owner + suggestion(k, all) + "; allowed: " + joined(all));
    }
}

// ---- values

Real JsonInput::real(const json& v, const Where& w, bool bounded) const {
    if (!v.is_number()) fail(w, "must be a number, got " + describeValue(v));
    Real x = v.get<Real>();
    if (!std::isfinite(x)) fail(w, "must be a finite number, got " + formatReal(x));
    if (bounded && std::fabs(x) > m_limits.maxMagnitude) {
        fail(w, "magnitude " + formatReal(x) + " exceeds the limit " +
                    formatReal(m_limits.maxMagnitude));
    }
    return x;
}

Real JsonInput::optionalReal(const json& obj, const Where& w, const char* key,
                             Real fallback) const {
    const json* v = find(obj, key);
    return v ? real(*v, w.key(key)) : fallback;
}

Real JsonInput::requireReal(const json& obj, const Where& w, const char* key) const {
    return real(require(obj, w, key), w.key(key));
}

std::int64_t JsonInput::integer(const json& v, const Where& w, std::int64_t lo,
                                std::int64_t hi) const {
    if (!v.is_number()) fail(w, "must be an integer, got " + describeValue(v));
    std::int64_t n = 0;
    bool inRange = true;
    if (v.is_number_unsigned()) {
        json::number_unsigned_t u = v.get<json::number_unsigned_t>();
        inRange = u <= static_cast<json::number_unsigned_t>(hi);
        n = inRange ? static_cast<std::int64_t>(u) : hi;
    } else if (v.is_number_integer()) {
        n = v.get<std::int64_t>();
    } else {
        Real x = v.get<Real>();
        if (!std::isfinite(x) || std::floor(x) != x) {
            fail(w, "must be an integer, got " + describeValue(v));
        }
        if (x < -9.2e18 || x > 9.2e18) {
            inRange = false;
        } else {
            n = static_cast<std::int64_t>(x);
        }
    }
    if (!inRange || n < lo || n > hi) {
        fail(w, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                    "], got " + v.dump());
    }
    return n;
}

const std::string& JsonInput::string(const json& v, const Where& w) const {
    if (!v.is_string()) fail(w, "must be a string, got " + describeValue(v));
    return v.get_ref<const std::string&>();
}

const json& JsonInput::array(const json& v, const Where& w, const char* what) const {
    if (!v.is_array()) fail(w, std::string("must be ") + what + ", got " + describeValue(v));
    return v;
}

void JsonInput::numbers(const json& v, const Where& w, Real* out, std::size_t n,
                        bool bounded) const {
    std::string what = "an array of " + std::to_string(n) + " numbers";
    array(v, w, what.c_str());
    if (v.size() != n) {
        fail(w, "must have " + std::to_string(n) + " numbers, got " + std::to_string(v.size()));
    }
    for (std::size_t i = 0; i < n; ++i)
        out[i] = real(v[i], w.at(static_cast<std::int64_t>(i)), bounded);
}

Vec3 JsonInput::vec3(const json& v, const Where& w) const {
    std::array<Real, 3> a = numbers<3>(v, w);
    return Vec3(a[0], a[1], a[2]);
}

Vec3 JsonInput::requireVec3(const json& obj, const Where& w, const char* key) const {
    return vec3(require(obj, w, key), w.key(key));
}

void JsonInput::fixedPoints(const json& v, const Where& w, Vec3* const* out, std::size_t n) const {
    std::string what = "an array of " + std::to_string(n) + " points";
    array(v, w, what.c_str());
    if (v.size() != n) {
        fail(w, "must have " + std::to_string(n) + " points, got " + std::to_string(v.size()));
    }
    for (std::size_t i = 0; i < n; ++i) *out[i] = vec3(v[i], w.at(static_cast<std::int64_t>(i)));
}

std::vector<Vec3> JsonInput::points(const json& v, const Where& w) const {
    array(v, w, "an array of points [x, y, z]");
    std::vector<Vec3> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
        out.push_back(vec3(v[i], w.at(static_cast<std::int64_t>(i))));
    return out;
}

}  // namespace blobtree::detail
