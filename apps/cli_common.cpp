#include "cli_common.h"

#include <sys/resource.h>

#include <unordered_set>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace blobtree::cli {

namespace {

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
        s.remove_suffix(1);
    }
    return s;
}

/// Parses a whole field as a decimal number (an optional leading '+' is allowed).
bool parseNumber(std::string_view s, double& v) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    std::from_chars_result r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::vector<std::string_view> splitFields(std::string_view line) {
    std::vector<std::string_view> fields;
    std::size_t start = 0;
    while (true) {
        std::size_t comma = line.find(',', start);
        fields.push_back(
            trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
        if (comma == std::string_view::npos) break;
        start = comma + 1;
    }
    return fields;
}

std::string excerpt(std::string_view s) {
    std::string e(s.substr(0, 40));
    if (s.size() > 40) e += "...";
    return "\"" + e + "\"";
}

}  // namespace

std::vector<double> parseCsvRows(const std::string& text, const std::string& name,
                                 std::size_t columns, const std::string& columnNames) {
    std::vector<double> values;
    std::string_view all(text);
    std::size_t lineNo = 0;
    bool seenContent = false;
    std::size_t pos = 0;
    while (pos < all.size()) {
        std::size_t end = all.find('\n', pos);
        if (end == std::string_view::npos) end = all.size();
        std::string_view line = trim(all.substr(pos, end - pos));
        pos = end + 1;
        ++lineNo;
        if (line.empty()) continue;
        std::vector<std::string_view> fields = splitFields(line);
        bool first = !seenContent;
        seenContent = true;
        if (first) {
            bool anyNumber = std::any_of(fields.begin(), fields.end(), [](std::string_view f) {
                double x;
                return parseNumber(f, x);
            });
            if (!anyNumber) continue;  // a header line such as "x,y,z"
        }
        std::string where = name + ":" + std::to_string(lineNo) + ": ";
        if (fields.size() != columns) {
            throw InputError(where + "expected " + std::to_string(columns) +
                             " comma-separated numbers " + columnNames + ", got " +
                             std::to_string(fields.size()) + " field" +
                             (fields.size() == 1 ? "" : "s") + " in " + excerpt(line));
        }
        for (std::size_t i = 0; i < columns; ++i) {
            double v = 0;
            if (!parseNumber(fields[i], v)) {
                throw InputError(where + "field " + std::to_string(i + 1) +
                                 " is not a number: " + excerpt(fields[i]));
            }
            if (!std::isfinite(v)) {
                throw InputError(where + "field " + std::to_string(i + 1) +
                                 " is not finite: " + excerpt(fields[i]));
            }
            values.push_back(v);
        }
    }
    return values;
}

std::string displayName(const std::string& path) { return path == "-" ? "<stdin>" : path; }

std::string readInput(const std::string& path) {
    return path == "-" ? readStream(stdin, displayName(path), kMaxInputBytes)
                       : readFile(path, kMaxInputBytes);
}

Scene loadSceneArgument(const std::string& path) { return loadScene(path); }

Program compileScene(const Scene& scene, const std::string& path) {
    try {
        return compile(scene.root, scene.params);
    } catch (const InvalidArgument& e) {
        std::string where = e.field().empty() ? "root" : "root." + e.field();
        throw InputError(displayName(path) + ": " + where + ": " + e.what());
    }
}

namespace {

AtomicFileOptions outputFileOptions() {
    AtomicFileOptions options;
    options.allowEmpty = true;
    return options;
}

[[noreturn]] void throwStdoutError(int err) {
    std::string reason = std::strerror(err != 0 ? err : EIO);
    throw IoError("<stdout>", "cannot write <stdout>: " + reason, reason);
}

}  // namespace

OutputFile::OutputFile(const std::string& path) {
    if (!path.empty() && path != "-") m_file.emplace(path, outputFileOptions());
}

void OutputFile::write(const char* data, std::size_t size) {
    if (m_file) {
        m_file->write(data, size);
    } else if (size > 0 && std::fwrite(data, 1, size, stdout) != size) {
        throwStdoutError(errno);
    }
}

void OutputFile::commit() {
    if (m_file) {
        m_file->commit();
    } else if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
        throwStdoutError(errno);
    }
}

void throwMissingAdapter(const std::string& what, const char* package, const char* option) {
    throw InputError(what + " needs " + package + ", and this blobtree was built without it (" +
                     option + "=OFF)");
}

void appendReal17(std::string& out, double v) {
    char buf[40];
    int n = std::snprintf(buf, sizeof buf, "%.17g", v);
    out.append(buf, static_cast<std::size_t>(n));
}

void appendReal17Columns(std::string& out, const Vec3& v) {
    for (int k = 0; k < 3; ++k) {
        out += ',';
        appendReal17(out, v[k]);
    }
}

void addSceneArgument(CLI::App& sub, std::string& scene) {
    sub.add_option("scene", scene, "Scene file (JSON); - reads standard input")->required();
}

void addMethodOption(CLI::App& sub, std::string& method) {
    sub.add_option("--method", method,
                   "Ray intersection: auto (default; exact where the tree allows: polynomial "
                   "spans of point blobs, interval CSG of implicit shapes), exact (the same), "
                   "generic (interval-bounded bisection everywhere)")
        ->check(CLI::IsMember({"auto", "exact", "generic"}));
}

IntersectMethod intersectMethodFromName(const std::string& method) {
    if (method == "generic") return IntersectMethod::Generic;
    if (method == "exact") return IntersectMethod::Exact;
    return IntersectMethod::Auto;
}

}  // namespace blobtree::cli

namespace blobtree::cli {

double peakMemoryMiB() {
    struct rusage u {};
    if (getrusage(RUSAGE_SELF, &u) != 0) return 0;
    return double(u.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

Real sceneParticleRadius(const Tree& root) {
    Real r = 0;
    std::vector<const Node*> stack{root.id()};
    std::unordered_set<const Node*> seen;
    while (!stack.empty()) {
        const Node* n = stack.back();
        stack.pop_back();
        if (!seen.insert(n).second) continue;
        if (n->type == NodeType::Particles) {
            Real pr = n->particles().input.particleRadius;
            if (pr > 0 && (r == 0 || pr < r)) r = pr;
        }
        for (const Tree& c : n->children) stack.push_back(c.id());
    }
    return r;
}

}  // namespace blobtree::cli
