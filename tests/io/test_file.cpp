// The io module: AtomicFile (unique temporary names, nothing half written, concurrent writers
// of one path, failures that leave nothing behind), AtomicFileBuf (a std::ostream over it) and
// readFile / readStream.

#include <blobtree/io/atomic_streambuf.h>
#include <blobtree/io/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace blobtree;
namespace fs = std::filesystem;

namespace {

/// A fresh directory under the temporary directory, removed with its files at the end.
class TempDir {
  public:
    TempDir() {
        std::string pattern = (fs::temp_directory_path() / "blobtree_io_XXXXXX").string();
        REQUIRE(::mkdtemp(pattern.data()));
        m_path = pattern;
    }
    ~TempDir() {
        std::error_code ec;
        fs::permissions(m_path, fs::perms::owner_all, fs::perm_options::add, ec);
        fs::remove_all(m_path, ec);
    }
    std::string file(const std::string& name) const { return (m_path / name).string(); }
    std::vector<std::string> entries() const {
        std::vector<std::string> names;
        for (const auto& e : fs::directory_iterator(m_path)) names.push_back(e.path().filename());
        std::sort(names.begin(), names.end());
        return names;
    }

  private:
    fs::path m_path;
};

std::string contents(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

void writePlain(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

/// The message of the IoError that @p f throws ("" if none).
template <class F>
std::string ioErrorOf(F&& f) {
    try {
        f();
    } catch (const IoError& e) {
        return e.what();
    }
    return "";
}

/// A soft limit on the size of written files (RLIMIT_FSIZE), restored on destruction; writes
/// past it fail with EFBIG (SIGXFSZ is ignored meanwhile). It binds root too, unlike the
/// permissions of a directory.
class FileSizeLimit {
  public:
    explicit FileSizeLimit(rlim_t bytes) {
        REQUIRE(::getrlimit(RLIMIT_FSIZE, &m_saved) == 0);
        m_oldHandler = std::signal(SIGXFSZ, SIG_IGN);
        rlimit r = m_saved;
        r.rlim_cur = bytes;
        REQUIRE(::setrlimit(RLIMIT_FSIZE, &r) == 0);
    }
    ~FileSizeLimit() {
        ::setrlimit(RLIMIT_FSIZE, &m_saved);
        std::signal(SIGXFSZ, m_oldHandler);
    }

  private:
    rlimit m_saved{};
    void (*m_oldHandler)(int) = nullptr;
};

}  // namespace

TEST_CASE("io: AtomicFile writes under a unique temporary name and renames on commit", "[io]") {
    TempDir dir;
    std::string target = dir.file("out.png");
    {
        AtomicFile f(target);
        std::string tmp = f.temporaryPath();
        // NAME.XXXXXX.tmp beside the target
        CHECK(fs::path(tmp).parent_path() == fs::path(target).parent_path());
        std::string name = fs::path(tmp).filename();
        CHECK(name.size() == std::string("out.png.XXXXXX.tmp").size());
        CHECK(name.rfind("out.png.", 0) == 0);
        CHECK(name.substr(name.size() - 4) == ".tmp");
        CHECK(fs::exists(tmp));
        f.write(std::string("hello "));
        std::fputs("world", f.stream());
        CHECK(!fs::exists(target));
        f.commit();
        CHECK(!fs::exists(tmp));
    }
    CHECK(contents(target) == "hello world");
    CHECK(dir.entries() == std::vector<std::string>{"out.png"});
    // The mode a plain open gives: 0666 less the umask
    mode_t mask = ::umask(0);
    ::umask(mask);
    struct stat st {};
    REQUIRE(::stat(target.c_str(), &st) == 0);
    CHECK((st.st_mode & 0777) == (0666 & ~mask));

    // Two files open at once get different names; the extension is kept on request
    AtomicFileOptions keep;
    keep.keepExtension = true;
    AtomicFile a(dir.file("m.obj"), keep), b(dir.file("m.obj"), keep);
    CHECK(a.temporaryPath() != b.temporaryPath());
    CHECK(fs::path(a.temporaryPath()).extension() == ".obj");
    CHECK(fs::path(a.temporaryPath()).filename().string().rfind("m.obj.", 0) == 0);
}

TEST_CASE("io: an AtomicFile that is not committed leaves the old target intact", "[io]") {
    TempDir dir;
    std::string target = dir.file("keep.txt");
    writePlain(target, "old content");
    {
        AtomicFile f(target);
        f.write(std::string("partial new"));
    }
    CHECK(contents(target) == "old content");
    CHECK(dir.entries() == std::vector<std::string>{"keep.txt"});
    // A file written by name (another library's writer) is committed the same way
    {
        AtomicFile f(target);
        writePlain(f.temporaryPath(), "by name");
        f.commit();
    }
    CHECK(contents(target) == "by name");
    // An empty result means a writer failed silently, unless empty files are allowed
    CHECK(ioErrorOf([&] {
              AtomicFile f(target);
              f.commit();
          }) == "cannot write " + target + ": the writer produced no data");
    CHECK(contents(target) == "by name");
    writeFileAtomically(target, "");
    CHECK(fs::file_size(target) == 0);
    CHECK(dir.entries() == std::vector<std::string>{"keep.txt"});
}

TEST_CASE("io: concurrent writers of one path never mix their contents", "[io]") {
    TempDir dir;
    std::string target = dir.file("shared.bin");
    // Large contents written in many small pieces, so that the writers interleave
    const std::size_t size = std::size_t(1) << 20;
    std::string content[2] = {std::string(size, 'a'), std::string(size, 'b')};
    for (std::size_t i = 0; i < size; i += 4096) content[1][i] = 'B';
    for (int round = 0; round < 20; ++round) {
        bool ok[2] = {false, false};
        std::vector<std::thread> writers;
        for (int w = 0; w < 2; ++w) {
            writers.emplace_back([&, w] {
                AtomicFile f(target);
                for (std::size_t i = 0; i < size; i += 997) {
                    f.write(content[w].data() + i, std::min<std::size_t>(997, size - i));
                }
                f.commit();
                ok[w] = true;
            });
        }
        for (std::thread& t : writers) t.join();
        CHECK(ok[0]);
        CHECK(ok[1]);
        std::string result = contents(target);
        CHECK((result == content[0] || result == content[1]));
    }
    CHECK(dir.entries() == std::vector<std::string>{"shared.bin"});
}

TEST_CASE("io: a failing write leaves no temporary file and no target", "[io]") {
    TempDir dir;
    // The directory does not exist
    std::string missing = dir.file("no/such/dir/out.csv");
    CHECK(ioErrorOf([&] { writeFileAtomically(missing, "x"); }) ==
          "cannot write " + missing + ": directory '" + dir.file("no/such/dir") +
              "' does not exist");
    // The target is a directory; the target's directory is a file
    fs::create_directory(dir.file("adir"));
    CHECK(ioErrorOf([&] { writeFileAtomically(dir.file("adir"), "x"); }) ==
          "cannot write " + dir.file("adir") + ": is a directory");
    writePlain(dir.file("afile"), "f");
    CHECK(ioErrorOf([&] { writeFileAtomically(dir.file("afile/out"), "x"); }) ==
          "cannot write " + dir.file("afile/out") + ": '" + dir.file("afile") +
              "' is not a directory");
    CHECK(ioErrorOf([&] { AtomicFile f(""); }) == "cannot write: the file name is empty");
    CHECK(dir.entries() == std::vector<std::string>{"adir", "afile"});
    fs::remove(dir.file("afile"));
    fs::remove(dir.file("adir"));

    // A write error after the temporary file was made (the disk refuses: EFBIG past the file
    // size limit): the temporary file is removed, the old target keeps its content
    std::string target = dir.file("big.bin");
    std::string payload(1 << 16, 'x');
    {
        FileSizeLimit limit(1000);
        std::string e = ioErrorOf([&] { writeFileAtomically(target, payload); });
        CHECK(e == "cannot write " + target + ": " + std::strerror(EFBIG));
        CHECK(dir.entries().empty());
        writePlain(target, "old");
        e = ioErrorOf([&] {
            AtomicFile f(target);
            std::FILE* s = f.stream();
            std::fwrite(payload.data(), 1, payload.size(), s);  // the stream's error is
            f.commit();                                         // reported by commit()
        });
        CHECK(e.rfind("cannot write " + target + ": ", 0) == 0);
    }
    CHECK(contents(target) == "old");
    CHECK(dir.entries() == std::vector<std::string>{"big.bin"});

    // An unwritable directory (root may write anywhere: only checked for other users)
    if (::geteuid() != 0) {
        std::string ro = dir.file("ro");
        fs::create_directory(ro);
        fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
        std::string path = ro + "/out.txt";
        CHECK(ioErrorOf([&] { writeFileAtomically(path, "x"); }) ==
              "cannot write " + path + ": " + std::strerror(EACCES));
        CHECK_THROWS_AS(checkWritable(path), IoError);
        CHECK(fs::is_empty(ro));
        fs::permissions(ro, fs::perms::owner_all);
    }
}

TEST_CASE("io: checkWritable touches nothing that exists", "[io]") {
    TempDir dir;
    std::string target = dir.file("out.png");
    CHECK_NOTHROW(checkWritable(target));
    CHECK(dir.entries().empty());
    // An existing target and a file under the old fixed temporary name are left as they are
    writePlain(target, "image");
    writePlain(target + ".tmp", "someone else's");
    CHECK_NOTHROW(checkWritable(target));
    CHECK(contents(target) == "image");
    CHECK(contents(target + ".tmp") == "someone else's");
    writeFileAtomically(target, "new image");
    CHECK(contents(target) == "new image");
    CHECK(contents(target + ".tmp") == "someone else's");
    CHECK(dir.entries() == std::vector<std::string>{"out.png", "out.png.tmp"});
    CHECK_THROWS_AS(checkWritable(dir.file("missing/out.png")), IoError);
}

TEST_CASE("io: readFile reads whole files within a limit and names the path", "[io]") {
    TempDir dir;
    std::string path = dir.file("in.txt");
    std::string text = "line 1\nline 2\n";
    text += std::string(200000, 'z');  // more than one read buffer
    writePlain(path, text);
    CHECK(readFile(path, text.size()) == text);
    CHECK(readFile(path, 1u << 31) == text);
    CHECK(ioErrorOf([&] { readFile(path, text.size() - 1); }) ==
          path + ": larger than the limit of " + std::to_string(text.size() - 1) + " bytes");
    CHECK(ioErrorOf([&] { readFile(dir.file("missing.txt"), 100); }) ==
          dir.file("missing.txt") + ": cannot open: " + std::strerror(ENOENT));
    CHECK(ioErrorOf([&] { readFile(dir.file("."), 100); }) == dir.file(".") + ": is a directory");
    try {
        readFile(dir.file("missing.txt"), 100);
        FAIL("no exception");
    } catch (const IoError& e) {
        CHECK(e.path() == dir.file("missing.txt"));
        CHECK(e.reason() == std::string("cannot open: ") + std::strerror(ENOENT));
        CHECK(e.kind() == ErrorKind::BadInput);
        CHECK(e.exitStatus() == 2);
    }
    writePlain(dir.file("empty"), "");
    CHECK(readFile(dir.file("empty"), 0).empty());

    // A stream: the limit is checked while reading (a pipe has no size)
    std::FILE* f = std::fopen(path.c_str(), "rb");
    REQUIRE(f);
    CHECK(ioErrorOf([&] { readStream(f, "<stdin>", 10); }) ==
          "<stdin>: larger than the limit of 10 bytes");
    std::rewind(f);
    CHECK(readStream(f, "<stdin>", text.size()) == text);
    std::fclose(f);
}

TEST_CASE("io: AtomicFileBuf writes and seeks like a file stream and reports a failed write",
          "[io]") {
    TempDir dir;
    std::string target = dir.file("s.bin");
    // Written with a placeholder patched by a seek back, as archive writers do
    std::string body;
    for (int i = 0; i < 20000; ++i) body += std::to_string(i) + (i % 7 ? ',' : '\n');
    {
        AtomicFile f(target);
        AtomicFileBuf buf(f);
        std::ostream os(&buf);
        os << "HEADER:00000000\n";
        std::streampos end = os.tellp();
        CHECK(end == std::streampos(16));
        os.write(body.data(), std::streamsize(body.size()));
        os.put('!');
        std::streampos total = os.tellp();
        os.seekp(7);
        os << "12345678";
        os.seekp(total);
        os << "end";
        buf.check(os);
        CHECK(buf.error() == 0);
        f.commit();
    }
    CHECK(contents(target) == "HEADER:12345678\n" + body + "!end");

    // Past the file size limit: EFBIG is kept and named; nothing is committed, the old file
    // stays
    writePlain(target, "old");
    {
        FileSizeLimit limit(4096);
        std::string e = ioErrorOf([&] {
            AtomicFile f(target);
            AtomicFileBuf buf(f);
            std::ostream os(&buf);
            os.write(body.data(), std::streamsize(body.size()));
            os.seekp(0);
            os << "late";
            CHECK(buf.error() == EFBIG);
            buf.check(os);
            f.commit();
        });
        CHECK(e == "cannot write " + target + ": " + std::strerror(EFBIG));
    }
    CHECK(contents(target) == "old");
    CHECK(dir.entries() == std::vector<std::string>{"s.bin"});

    // A stream put in a failed state by its writer without a write error
    std::string e = ioErrorOf([&] {
        AtomicFile f(target);
        AtomicFileBuf buf(f);
        std::ostream os(&buf);
        os.setstate(std::ios_base::failbit);
        buf.check(os, "the encoder failed");
        f.commit();
    });
    CHECK(e == "cannot write " + target + ": the encoder failed");
    CHECK(contents(target) == "old");
}
