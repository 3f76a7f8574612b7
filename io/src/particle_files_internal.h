#pragma once
// What the particle file sources (particle_files*.cpp) share: the readers and writers of each
// format, the writers' checks and number texts, and big- or little-endian binary values.

#include <blobtree/io/particle_files.h>
#include <blobtree/io/text_cursor.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

namespace blobtree::particle_files {

ParticleArrays readVtk(std::string_view data, const std::string& name);
ParticleArrays readPly(std::string_view data, const std::string& name);
ParticleArrays readPdb(std::string_view data, const std::string& name);
ParticleArrays readCif(std::string_view data, const std::string& name);

std::string writeVtk(const ParticleArrays& p, const ParticleEncoding& e);
std::string writePly(const ParticleArrays& p, const ParticleEncoding& e);

/// "NAME: byte B: REASON".
[[noreturn]] void byteError(const std::string& name, std::size_t byte, const std::string& reason);

/// @p s quoted for a message: 'TEXT', at most 40 characters (then ...), control characters
/// (line ends among them) shown as '?', so that a message stays one line.
std::string excerpt(std::string_view s);

/// Appends the shortest text that reads back as @p v (as a double with @p doubles, else as the
/// float nearest @p v).
void appendNumber(std::string& out, double v, bool doubles);

/// Appends @p v as a float or double of the given byte order.
void appendBinary(std::string& out, double v, bool doubles, bool bigEndian);

/// Appends the 4 bytes of @p v in the given byte order.
void appendInt32(std::string& out, std::int32_t v, bool bigEndian);

/// Asks the system to back the @p bytes at @p p with huge pages where it can (Linux:
/// madvise MADV_HUGEPAGE on the whole 2 MiB pages inside the range; nothing elsewhere or for
/// less than 4 MiB). Filling fresh memory page by page of 4 KiB costs more than parsing
/// binary particles; the advice changes no value.
void adviseHugePages(void* p, std::size_t bytes);

/// @p v reserved for @p n elements, with huge pages advised before anything touches them.
template <typename T>
void reserveLarge(std::vector<T>& v, std::size_t n) {
    v.reserve(n);
    adviseHugePages(v.data(), n * sizeof(T));
}

/// @p v resized to @p n elements, with huge pages advised before anything touches them.
template <typename T>
void resizeLarge(std::vector<T>& v, std::size_t n) {
    reserveLarge(v, n);
    v.resize(n);
}

/// The value of type T stored at @p p in the given byte order.
template <typename T>
T loadBinary(const char* p, bool bigEndian) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, p, sizeof b);
    if (bigEndian == kLittleEndian) std::reverse(b, b + sizeof b);
    T v;
    std::memcpy(&v, b, sizeof v);
    return v;
}

}  // namespace blobtree::particle_files
