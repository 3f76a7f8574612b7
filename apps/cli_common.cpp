#include "cli_common.h"

#include <sys/stat.h>
#include <unistd.h>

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
    std::FILE* in = stdin;
    if (path != "-") {
        struct stat st {};
        if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
            throw InputError(path + ": is a directory");
        }
        in = std::fopen(path.c_str(), "rb");
        if (!in) throw InputError(path + ": cannot open: " + std::strerror(errno));
    }
    std::string text;
    char buf[1 << 16];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, in)) > 0) text.append(buf, n);
    bool failed = std::ferror(in) != 0;
    int err = errno;
    if (in != stdin) std::fclose(in);
    if (failed) throw InputError(displayName(path) + ": cannot read: " + std::strerror(err));
    return text;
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

OutputFile::OutputFile(const std::string& path) : m_path(path) {
    if (path.empty() || path == "-") {
        m_isStdout = true;
        m_stream = stdout;
        return;
    }
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
        throw InputError("cannot write " + path + ": is a directory");
    }
    std::string pattern = path + ".tmp.XXXXXX";
    std::vector<char> name(pattern.begin(), pattern.end());
    name.push_back('\0');
    int fd = ::mkstemp(name.data());
    if (fd < 0) throw InputError("cannot write " + path + ": " + std::strerror(errno));
    m_tmp = name.data();
    mode_t mask = ::umask(0);
    ::umask(mask);
    (void)::fchmod(fd, 0666 & ~mask);
    m_stream = ::fdopen(fd, "wb");
    if (!m_stream) {
        int err = errno;
        ::close(fd);
        ::unlink(m_tmp.c_str());
        throw InputError("cannot write " + path + ": " + std::strerror(err));
    }
}

OutputFile::~OutputFile() {
    if (m_isStdout || m_committed) return;
    if (m_stream) std::fclose(m_stream);
    ::unlink(m_tmp.c_str());
}

void OutputFile::write(const char* data, std::size_t size) {
    if (size > 0 && std::fwrite(data, 1, size, m_stream) != size) {
        throw InputError("cannot write " + displayName(m_path.empty() ? "-" : m_path) + ": " +
                         std::strerror(errno));
    }
}

void OutputFile::commit() {
    std::string name = m_isStdout ? std::string("<stdout>") : m_path;
    if (m_isStdout) {
        if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
            throw InputError("cannot write " + name + ": " + std::strerror(errno));
        }
        m_committed = true;
        return;
    }
    bool ok = std::fflush(m_stream) == 0 && !std::ferror(m_stream);
    int err = errno;
    ok = (std::fclose(m_stream) == 0) && ok;
    if (!ok && err == 0) err = errno;
    m_stream = nullptr;
    if (ok && std::rename(m_tmp.c_str(), m_path.c_str()) != 0) {
        ok = false;
        err = errno;
    }
    if (!ok) {
        ::unlink(m_tmp.c_str());
        m_committed = true;
        throw InputError("cannot write " + name + ": " + std::strerror(err));
    }
    m_committed = true;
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

}  // namespace blobtree::cli
