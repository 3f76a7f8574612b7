#pragma once
/// @file atomic_file.h
/// Files are written under a temporary name in the target's directory and renamed onto the
/// target when complete, so a reader never sees a half-written file and a failed write leaves
/// the target untouched (used by the .vdb and mesh writers).

#include <string>

namespace blobtree {

class AtomicFile {
public:
    /// Checks that @p path can be written (its directory exists, it is not a directory) and
    /// creates the temporary file ".<name>.tmp-<pid>-<n><extension>" beside it (the extension
    /// is kept, writers choose their format by it). Throws IoError naming @p path and the
    /// reason.
    explicit AtomicFile(std::string path);
    /// Removes the temporary file unless commit() succeeded.
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::string& path() const { return m_path; }
    const std::string& temporaryPath() const { return m_tmp; }
    /// Renames the temporary file onto path(). Throws IoError if the temporary file is missing
    /// or empty, or the rename fails.
    void commit();

private:
    std::string m_path, m_tmp;
    bool m_committed = false;
};

/// Throws IoError (as AtomicFile does) unless @p path could be written; leaves nothing behind.
/// For checking an output path before a long computation.
void checkWritable(const std::string& path);

}  // namespace blobtree
