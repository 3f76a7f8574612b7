#include <blobtree/polygonize/atomic_file.h>
#include <blobtree/polygonize/errors.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include <unistd.h>

namespace blobtree {

namespace fs = std::filesystem;

AtomicFile::AtomicFile(std::string path) : m_path(std::move(path)) {
    if (m_path.empty()) throw IoError(m_path, "cannot write '': empty file name");
    fs::path p(m_path);
    std::error_code ec;
    if (fs::is_directory(p, ec))
        throw IoError(m_path, "cannot write '" + m_path + "': it is a directory");
    fs::path dir = p.parent_path();
    if (dir.empty()) dir = ".";
    if (!fs::is_directory(dir, ec))
        throw IoError(m_path, "cannot write '" + m_path + "': directory '" + dir.string() +
                                  "' does not exist");
    static std::atomic<unsigned> counter{0};
    fs::path tmp = dir / ("." + p.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                          std::to_string(counter.fetch_add(1)) + p.extension().string());
    m_tmp = tmp.string();
    std::ofstream probe(m_tmp, std::ios::binary | std::ios::trunc);
    if (!probe) {
        int err = errno;
        throw IoError(m_path, "cannot write '" + m_path + "': " + std::strerror(err));
    }
}

AtomicFile::~AtomicFile() {
    if (!m_committed && !m_tmp.empty()) {
        std::error_code ec;
        fs::remove(m_tmp, ec);
    }
}

void AtomicFile::commit() {
    std::error_code ec;
    auto size = fs::file_size(m_tmp, ec);
    if (ec || size == 0)
        throw IoError(m_path, "cannot write '" + m_path + "': the writer produced no data");
    fs::rename(m_tmp, m_path, ec);
    if (ec) throw IoError(m_path, "cannot write '" + m_path + "': " + ec.message());
    m_committed = true;
}

void checkWritable(const std::string& path) { AtomicFile probe(path); }

}  // namespace blobtree
