#pragma once
/// @file json_input.h
/// Internal: typed access to a scene's JSON DOM that refuses a wrong value with a SceneError
/// naming its JSON path, and the "did you mean" hints of those refusals.

#include <blobtree/scene/scene.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "json_document.h"

namespace blobtree::detail {

using json = nlohmann::json;

/// A node's place in the document: its parent's segment, then its key and/or index.
struct PathSegment {
    std::int64_t parent = -1;
    std::string_view key;
    std::int64_t index = -1;
};

/// A JSON path: a node's segment plus up to four more steps, formatted only on error.
struct Where {
    std::int64_t segment = -1;
    std::array<PathStep, 4> extra{};
    int count = 0;

    Where key(std::string_view k) const { return with(PathStep{k, -1}); }
    Where at(std::int64_t i) const { return with(PathStep{{}, i}); }
    Where with(const PathStep& step) const {
        Where w = *this;
        if (w.count < static_cast<int>(w.extra.size())) {
            w.extra[static_cast<std::size_t>(w.count++)] = step;
        }
        return w;
    }
};

/// Shortest text that reads back to @p v.
std::string formatReal(Real v);

/// Levenshtein distance, for "did you mean" hints.
std::size_t editDistance(std::string_view a, std::string_view b);

/// " (did you mean "X"?)" for the candidate X nearest to @p word (the first of the nearest),
/// if it is near enough; else empty.
template <typename Names>
std::string suggestion(std::string_view word, const Names& candidates) {
    std::string best;
    std::size_t bestDistance = 3;
    for (const auto& c : candidates) {
        std::string_view cand(c);
        std::size_t d = editDistance(word, cand);
        // A word that begins the candidate ("fov" for "fov_deg") is as good as a near miss
        bool prefix = word.size() >= 3 && cand.size() > word.size() &&
                      cand.compare(0, word.size(), word) == 0;
        if (prefix) d = std::min<std::size_t>(d, 2);
        if (d < bestDistance && d < cand.size()) {
            bestDistance = d;
            best = std::string(cand);
        }
    }
    return best.empty() ? std::string() : " (did you mean \"" + best + "\"?)";
}

/// The names separated by ", ".
template <typename Names>
std::string joined(const Names& names) {
    std::string out;
    for (const auto& n : names) {
        if (!out.empty()) out += ", ";
        out += n;
    }
    return out;
}

/// One scene file's JSON: the paths of its nodes, and reading values of the DOM with the
/// loader's limits. Every refusal throws SceneError(file, path, reason).
class JsonInput {
  public:
    JsonInput(std::string file, const SceneLimits& limits)
        : m_file(std::move(file)), m_limits(limits) {}

    const std::string& file() const { return m_file; }
    const SceneLimits& limits() const { return m_limits; }

    // ---- paths and errors

    /// A new path segment below @p parent (-1: the document); returns its index.
    std::int64_t addSegment(std::int64_t parent, std::string_view key, std::int64_t index);
    std::string pathOf(const Where& w) const;
    [[noreturn]] void fail(const Where& w, const std::string& reason) const;
    /// Rethrows a tree builder's refusal with the node's path and the builder's field.
    [[noreturn]] void failBuilder(const Where& w, const InvalidArgument& e) const;

    /// @p make() (a tree builder call), its refusal rethrown by failBuilder.
    template <typename Make>
    Tree built(const Where& w, Make&& make) const {
        try {
            return make();
        } catch (const InvalidArgument& e) {
            failBuilder(w, e);
        }
    }

    // ---- objects

    /// The member @p key of @p obj, or nullptr.
    static const json* find(const json& obj, const char* key);
    const json& require(const json& obj, const Where& w, const char* key) const;
    const json& object(const json& v, const Where& w, const char* what = "an object") const;
    /// Refuses keys of @p obj outside "type" (if @p withType) and @p allowed.
    void checkKeys(const json& obj, const Where& w, const std::vector<const char*>& allowed,
                   const std::string& owner, bool withType) const;

    // ---- values

    /// A finite number; @p bounded also limits its magnitude.
    Real real(const json& v, const Where& w, bool bounded = true) const;
    Real optionalReal(const json& obj, const Where& w, const char* key, Real fallback) const;
    Real requireReal(const json& obj, const Where& w, const char* key) const;
    /// An integer in [lo, hi]; a number with an integral value (3.0) counts as an integer.
    std::int64_t integer(const json& v, const Where& w, std::int64_t lo, std::int64_t hi) const;
    const std::string& string(const json& v, const Where& w) const;
    const json& array(const json& v, const Where& w, const char* what) const;

    /// An array of exactly @p n numbers, into @p out[0 .. n-1].
    void numbers(const json& v, const Where& w, Real* out, std::size_t n,
                 bool bounded = true) const;
    template <std::size_t N>
    std::array<Real, N> numbers(const json& v, const Where& w, bool bounded = true) const {
        std::array<Real, N> out{};
        numbers(v, w, out.data(), N, bounded);
        return out;
    }
    Vec3 vec3(const json& v, const Where& w) const;
    Vec3 requireVec3(const json& obj, const Where& w, const char* key) const;
    /// An array of exactly @p n points, into *out[0] .. *out[n-1].
    void fixedPoints(const json& v, const Where& w, Vec3* const* out, std::size_t n) const;
    /// An array of any number of points.
    std::vector<Vec3> points(const json& v, const Where& w) const;

  private:
    std::string m_file;
    SceneLimits m_limits;
    std::vector<PathSegment> m_segments;
};

}  // namespace blobtree::detail
