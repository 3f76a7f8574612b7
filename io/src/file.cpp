#include <blobtree/io/atomic_streambuf.h>
#include <blobtree/io/file.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

namespace blobtree {

namespace {

[[noreturn]] void throwWriteError(const std::string& path, const std::string& reason) {
    throw IoError(path, "cannot write " + path + ": " + reason, reason);
}

[[noreturn]] void throwReadError(const std::string& name, const std::string& reason) {
    throw IoError(name, name + ": " + reason, reason);
}

std::string errnoText(int err) { return std::strerror(err != 0 ? err : EIO); }

/// The process's umask. umask() can only be read by setting it, so the two calls are made
/// under a lock (against another AtomicFile in another thread).
mode_t currentUmask() {
    static std::mutex mutex;
    std::lock_guard<std::mutex> lock(mutex);
    mode_t mask = ::umask(0);
    ::umask(mask);
    return mask;
}

std::string limitReason(std::uint64_t maxBytes) {
    return "larger than the limit of " + std::to_string(maxBytes) + " bytes";
}

/// Appends all of @p in to @p out, refusing more than @p maxBytes in all.
void readAll(std::FILE* in, const std::string& name, std::uint64_t maxBytes, std::string& out) {
    char buf[1 << 16];
    while (true) {
        std::size_t n = std::fread(buf, 1, sizeof buf, in);
        out.append(buf, n);
        if (out.size() > maxBytes) throwReadError(name, limitReason(maxBytes));
        if (n < sizeof buf) {
            if (std::ferror(in)) throwReadError(name, "cannot read: " + errnoText(errno));
            return;
        }
    }
}

}  // namespace

AtomicFile::AtomicFile(std::string path, const AtomicFileOptions& options)
    : m_path(std::move(path)), m_options(options) {
    if (m_path.empty()) {
        throw IoError(m_path, "cannot write: the file name is empty", "the file name is empty");
    }
    namespace fs = std::filesystem;
    fs::path p(m_path);
    struct stat st {};
    if (p.filename().empty() || (::stat(m_path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))) {
        throwWriteError(m_path, "is a directory");
    }
    std::string dir = p.parent_path().string();
    if (dir.empty()) dir = ".";
    if (::stat(dir.c_str(), &st) != 0) {
        if (errno == ENOENT) throwWriteError(m_path, "directory '" + dir + "' does not exist");
    } else if (!S_ISDIR(st.st_mode)) {
        throwWriteError(m_path, "'" + dir + "' is not a directory");
    }
    std::string suffix = ".tmp";
    if (m_options.keepExtension) suffix += p.extension().string();
    std::string pattern = m_path + ".XXXXXX" + suffix;
    std::vector<char> name(pattern.begin(), pattern.end());
    name.push_back('\0');
    m_fd = ::mkostemps(name.data(), static_cast<int>(suffix.size()), O_CLOEXEC);
    if (m_fd < 0) throwWriteError(m_path, errnoText(errno));
    m_tmp = name.data();
    // mkstemp makes the file 0600: give it the mode a plain open would
    (void)::fchmod(m_fd, 0666 & ~currentUmask());
}

AtomicFile::~AtomicFile() {
    if (m_done) return;
    if (m_stream) {
        std::fclose(m_stream);
    } else if (m_fd >= 0) {
        ::close(m_fd);
    }
    ::unlink(m_tmp.c_str());
}

void AtomicFile::fail(const std::string& reason) {
    if (!m_done) {
        if (m_stream) {
            std::fclose(m_stream);
        } else if (m_fd >= 0) {
            ::close(m_fd);
        }
        m_stream = nullptr;
        m_fd = -1;
        ::unlink(m_tmp.c_str());
        m_done = true;
    }
    throwWriteError(m_path, reason);
}

std::FILE* AtomicFile::stream() {
    if (m_done) fail("the file was already closed");
    if (!m_stream) {
        m_stream = ::fdopen(m_fd, "wb");
        if (!m_stream) fail(errnoText(errno));
    }
    return m_stream;
}

void AtomicFile::write(const void* data, std::size_t size) {
    if (size == 0) return;
    if (m_done) fail("the file was already closed");
    if (m_stream) {
        if (std::fwrite(data, 1, size, m_stream) != size) fail(errnoText(errno));
        return;
    }
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
        ssize_t n = ::write(m_fd, p, size);
        if (n < 0) {
            if (errno == EINTR) continue;
            fail(errnoText(errno));
        }
        p += n;
        size -= static_cast<std::size_t>(n);
    }
}

void AtomicFile::commit() {
    if (m_done) fail("the file was already closed");
    int closeError = 0;
    if (m_stream) {
        if (std::fflush(m_stream) != 0 || std::ferror(m_stream)) closeError = errno ? errno : EIO;
        if (std::fclose(m_stream) != 0 && closeError == 0) closeError = errno;
    } else if (::close(m_fd) != 0) {
        closeError = errno;
    }
    m_stream = nullptr;
    m_fd = -1;
    if (closeError != 0) fail(errnoText(closeError));
    // The data may have been written by name (another library's writer): sync what the name
    // holds now.
    int fd = ::open(m_tmp.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(errnoText(errno));
    struct stat st {};
    int err = 0;
    if (::fstat(fd, &st) != 0) {
        err = errno;
    } else if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
        err = errno;  // EINVAL, EROFS: the file system does not sync, nothing to wait for
    }
    ::close(fd);
    if (err != 0) fail(errnoText(err));
    if (st.st_size == 0 && !m_options.allowEmpty) fail("the writer produced no data");
    if (std::rename(m_tmp.c_str(), m_path.c_str()) != 0) fail(errnoText(errno));
    m_done = true;
}

AtomicFileBuf::AtomicFileBuf(AtomicFile& file) : m_file(file), m_stream(file.stream()) {}

bool AtomicFileBuf::put(const char* s, std::size_t n) {
    if (m_error == 0 && std::fwrite(s, 1, n, m_stream) != n) m_error = errno != 0 ? errno : EIO;
    return m_error == 0;
}

AtomicFileBuf::pos_type AtomicFileBuf::failed(int err) {
    if (m_error == 0) m_error = err != 0 ? err : EIO;
    return pos_type(off_type(-1));
}

AtomicFileBuf::int_type AtomicFileBuf::overflow(int_type c) {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    char ch = traits_type::to_char_type(c);
    return put(&ch, 1) ? c : traits_type::eof();
}

std::streamsize AtomicFileBuf::xsputn(const char* s, std::streamsize n) {
    return n <= 0 || put(s, static_cast<std::size_t>(n)) ? n : 0;
}

AtomicFileBuf::pos_type AtomicFileBuf::seekoff(off_type off, std::ios_base::seekdir dir,
                                               std::ios_base::openmode) {
    if (m_error != 0) return pos_type(off_type(-1));
    int whence = dir == std::ios_base::beg   ? SEEK_SET
                 : dir == std::ios_base::cur ? SEEK_CUR
                                             : SEEK_END;
    if (::fseeko(m_stream, off, whence) != 0) return failed(errno);
    off_t at = ::ftello(m_stream);
    return at < 0 ? failed(errno) : pos_type(off_type(at));
}

AtomicFileBuf::pos_type AtomicFileBuf::seekpos(pos_type pos, std::ios_base::openmode mode) {
    return seekoff(off_type(pos), std::ios_base::beg, mode);
}

int AtomicFileBuf::sync() {
    if (m_error == 0 && std::fflush(m_stream) != 0) m_error = errno != 0 ? errno : EIO;
    return m_error == 0 ? 0 : -1;
}

void AtomicFileBuf::check(std::ostream& os, const std::string& writerFailed) {
    os.flush();
    if (m_error != 0) throwWriteError(m_file.path(), errnoText(m_error));
    if (!os) throwWriteError(m_file.path(), writerFailed);
}

void writeFileAtomically(const std::string& path, std::string_view data) {
    AtomicFileOptions options;
    options.allowEmpty = true;
    AtomicFile out(path, options);
    out.write(data);
    out.commit();
}

void checkWritable(const std::string& path) { AtomicFile probe(path); }

std::string readStream(std::FILE* in, const std::string& name, std::uint64_t maxBytes) {
    std::string text;
    readAll(in, name, maxBytes, text);
    return text;
}

std::string readFile(const std::string& path, std::uint64_t maxBytes) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) throwReadError(path, "cannot open: " + errnoText(errno));
    if (S_ISDIR(st.st_mode)) throwReadError(path, "is a directory");
    std::string text;
    if (S_ISREG(st.st_mode)) {
        if (static_cast<std::uint64_t>(st.st_size) > maxBytes) {
            throwReadError(path, limitReason(maxBytes));
        }
        text.reserve(static_cast<std::size_t>(st.st_size));
    }
    struct Closer {
        void operator()(std::FILE* f) const { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, Closer> f(std::fopen(path.c_str(), "rb"));
    if (!f) throwReadError(path, "cannot open: " + errnoText(errno));
    readAll(f.get(), path, maxBytes, text);
    return text;
}

}  // namespace blobtree
