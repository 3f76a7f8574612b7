#pragma once
/// @file file.h
/// Reading a whole file with a size limit, and writing files that appear complete or not at
/// all. Every error is an IoError whose message is one line naming the path:
/// "PATH: REASON" when reading, "cannot write PATH: REASON" when writing.

#include <blobtree/io/io_error.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace blobtree {

/// How an AtomicFile names and checks its temporary file.
struct AtomicFileOptions {
    /// The temporary name ends with the target's extension ("m.obj.Ab12Cd.tmp.obj" for
    /// "m.obj"), for writers that choose their format by the file name. Otherwise it is
    /// "NAME.XXXXXX.tmp".
    bool keepExtension = false;
    /// commit() accepts an empty file. Otherwise an empty file means that a writer failed
    /// without saying so, and commit() refuses it.
    bool allowEmpty = false;
};

/// A file written under a unique temporary name in its target's directory and renamed onto
/// the target by commit(), so that a reader never sees a half-written file, two writers of one
/// path never mix their contents (the last rename wins, whole), and a failed write leaves the
/// old file at the target intact. The temporary name is made by mkstemp (created exclusively,
/// six random characters: unique per process and call; it never replaces an existing file) and
/// gets the mode a plain open would give (0666 less the umask).
///
/// Write through write() or stream(), or let another library write temporaryPath() by name.
/// Destroyed without a successful commit(), the temporary file is removed.
class AtomicFile {
  public:
    /// Checks @p path (not empty, not a directory, its directory exists) and creates the
    /// temporary file. Throws IoError naming @p path and the reason.
    explicit AtomicFile(std::string path, const AtomicFileOptions& options = {});
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::string& path() const { return m_path; }
    const std::string& temporaryPath() const { return m_tmp; }
    /// The temporary file, open for binary writing.
    std::FILE* stream();
    /// Appends @p size bytes. Throws IoError on a write error.
    void write(const void* data, std::size_t size);
    void write(std::string_view data) { write(data.data(), data.size()); }
    /// Flushes the data to the disk (fsync) and renames the temporary file onto path(). Throws
    /// IoError, after removing the temporary file, on a write error, an empty file (unless
    /// allowed) or a failed rename.
    void commit();

  private:
    [[noreturn]] void fail(const std::string& reason);

    std::string m_path, m_tmp;
    AtomicFileOptions m_options;
    int m_fd = -1;
    std::FILE* m_stream = nullptr;
    bool m_done = false;
};

/// Writes @p data to @p path through an AtomicFile (an empty @p data gives an empty file).
void writeFileAtomically(const std::string& path, std::string_view data);

/// Throws IoError (as AtomicFile does) unless a file could be created beside @p path; for
/// checking an output path before a long computation. It creates and removes a temporary file
/// of a unique name: nothing that exists is touched.
void checkWritable(const std::string& path);

/// All of the file at @p path. Throws IoError "PATH: REASON" if it does not exist, is a
/// directory, cannot be read, or holds more than @p maxBytes bytes.
std::string readFile(const std::string& path, std::uint64_t maxBytes);

/// All of the open stream @p in (e.g. stdin), at most @p maxBytes bytes; @p name is the
/// stream's name in messages ("<stdin>"). Throws IoError "NAME: REASON".
std::string readStream(std::FILE* in, const std::string& name, std::uint64_t maxBytes);

}  // namespace blobtree
