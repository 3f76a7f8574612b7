#include <blobtree/io/file.h>
#include <blobtree/raymarch/render.h>

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace blobtree {

namespace {

/// The sRGB code of a linear value in float arithmetic (IEC 61966-2-1): clamped to [0, 1]
/// (NaN and infinities give 0), encoded, scaled to 255 and rounded to nearest.
unsigned char srgb8Formula(float v) {
    float c = std::isfinite(v) ? std::min(std::max(v, 0.f), 1.f) : 0.f;
    float s = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f;
    return static_cast<unsigned char>(std::lround(s * 255));
}

/// srgb8Formula without its pow per value. The formula is non-decreasing on the floats of
/// [0, 1] (checked on every one of them by the tests), so its code at c is the largest k whose
/// threshold (the least float with code >= k, found by bisection on the float's bits) is <= c.
/// The search starts from the code at the start of c's cell of width 1 / kCells: the code's
/// slope is at most 255 * 12.92 < kCells, so a cell holds at most one threshold.
class Srgb8Table {
  public:
    static constexpr int kCells = 4096;

    Srgb8Table() {
        const std::uint32_t oneBits = bitsOf(1.f);
        m_threshold[0] = 0.f;
        for (int k = 1; k <= 255; ++k) {
            // The least bits in (lo, hi] with code >= k (the code is 0 at 0 and 255 at 1)
            std::uint32_t lo = 0, hi = oneBits;
            while (hi - lo > 1) {
                std::uint32_t mid = lo + (hi - lo) / 2;
                if (srgb8Formula(floatOf(mid)) >= k)
                    hi = mid;
                else
                    lo = mid;
            }
            m_threshold[k] = floatOf(hi);
        }
        m_threshold[256] = std::numeric_limits<float>::infinity();
        for (int i = 0; i < kCells; ++i) m_cellStart[i] = srgb8Formula(float(i) / float(kCells));
    }

    unsigned char encode(float v) const {
        // Not above 0 (NaN too), or not below 1 (+inf gives 0, as in the formula)
        if (std::isnan(v) || !(v > 0)) return 0;  // isnan first: a NaN never compares
        if (!(v < 1)) return v == std::numeric_limits<float>::infinity() ? 0 : 255;
        // v * kCells is exact (a power of two); its cell in [0, kCells)
        int k = m_cellStart[int(v * float(kCells))];
        while (v >= m_threshold[k + 1]) ++k;
        return static_cast<unsigned char>(k);
    }

  private:
    static std::uint32_t bitsOf(float f) {
        std::uint32_t b;
        std::memcpy(&b, &f, sizeof b);
        return b;
    }
    static float floatOf(std::uint32_t b) {
        float f;
        std::memcpy(&f, &b, sizeof f);
        return f;
    }

    float m_threshold[257];
    unsigned char m_cellStart[kCells];
};

const Srgb8Table& srgb8Table() {
    static const Srgb8Table table;
    return table;
}

/// Where libpng's writes go: the file, and the errno of the first write that failed.
struct PngSink {
    std::FILE* file;
    int error = 0;
};

void pngWrite(png_structp png, png_bytep data, png_size_t size) {
    PngSink* sink = static_cast<PngSink*>(png_get_io_ptr(png));
    if (std::fwrite(data, 1, size, sink->file) != size) {
        sink->error = errno != 0 ? errno : EIO;
        png_error(png, "write error");
    }
}

void pngFlush(png_structp png) {
    PngSink* sink = static_cast<PngSink*>(png_get_io_ptr(png));
    if (std::fflush(sink->file) != 0) {
        sink->error = errno != 0 ? errno : EIO;
        png_error(png, "write error");
    }
}

/// libpng's errors end the encoding (by longjmp, to encode's setjmp) without a message on
/// standard error: the caller reports them, in one line.
void pngSilentError(png_structp png, png_const_charp) { png_longjmp(png, 1); }
void pngSilentWarning(png_structp, png_const_charp) {}

/// libpng reports errors by longjmp: keep the setjmp in a frame with no state to clobber.
bool encode(png_structp png, png_infop info, PngSink* sink, const Image& image,
            std::vector<unsigned char>& row) {
    if (setjmp(png_jmpbuf(png)) != 0) return false;
    png_set_write_fn(png, sink, pngWrite, pngFlush);
    png_set_IHDR(png, info, png_uint_32(image.width), png_uint_32(image.height), 8,
                 PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_write_info(png, info);
    const Srgb8Table& table = srgb8Table();
    // Locals: the stores through unsigned char may alias the image's fields
    const std::size_t rowSize = std::size_t(image.width) * 3;
    unsigned char* out = row.data();
    for (int y = 0; y < image.height; ++y) {
        const float* in = image.rgb.data() + std::size_t(y) * rowSize;
        for (std::size_t x = 0; x < rowSize; ++x) out[x] = table.encode(in[x]);
        png_write_row(png, out);
    }
    png_write_end(png, nullptr);
    return true;
}

}  // namespace

unsigned char linearToSrgb8(float linear) { return srgb8Table().encode(linear); }

void writePng(const Image& image, const std::string& path) {
    AtomicFile out(path);
    PngSink sink{out.stream()};
    std::vector<unsigned char> row(std::size_t(image.width) * 3);
    png_structp png =
        png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, pngSilentError, pngSilentWarning);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    bool ok = png && info && encode(png, info, &sink, image, row);
    png_destroy_write_struct(png ? &png : nullptr, info ? &info : nullptr);
    if (sink.error != 0) {
        std::string reason = std::strerror(sink.error);
        throw IoError(path, "cannot write " + path + ": " + reason, reason);
    }
    if (!ok) throw IoError(path, path + ": writing the PNG failed", "writing the PNG failed");
    out.commit();
}

}  // namespace blobtree
