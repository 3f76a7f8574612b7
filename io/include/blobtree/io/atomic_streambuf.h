#pragma once
/// @file atomic_streambuf.h
/// An AtomicFile as a std::ostream's buffer, for writers that take a stream.

#include <blobtree/io/file.h>

#include <ostream>
#include <streambuf>
#include <string>

namespace blobtree {

/// A seekable std::streambuf over an AtomicFile's stream(), for writers that take a
/// std::ostream (OpenVDB's archive, OpenMesh's writers; their writers by file name do not check
/// the stream after writing, so a file cut short by a full disk or the file size limit would
/// pass). It keeps the errno of its first failed write, seek or flush, which std::ostream only
/// reports as a state bit; after the first failure every operation fails.
class AtomicFileBuf : public std::streambuf {
  public:
    explicit AtomicFileBuf(AtomicFile& file);

    /// The errno of the first failure, 0 if none.
    int error() const { return m_error; }
    /// Flushes @p os (a stream over this buffer) and throws IoError "cannot write PATH: REASON"
    /// if a write failed (or @p os is in a failed state: REASON is then @p writerFailed).
    void check(std::ostream& os, const std::string& writerFailed = "the writer failed");

  protected:
    int_type overflow(int_type c) override;
    std::streamsize xsputn(const char* s, std::streamsize n) override;
    pos_type seekoff(off_type off, std::ios_base::seekdir dir,
                     std::ios_base::openmode mode) override;
    pos_type seekpos(pos_type pos, std::ios_base::openmode mode) override;
    int sync() override;

  private:
    bool put(const char* s, std::size_t n);
    pos_type failed(int err);

    AtomicFile& m_file;
    std::FILE* m_stream;
    int m_error = 0;
};

}  // namespace blobtree
