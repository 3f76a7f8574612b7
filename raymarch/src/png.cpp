#include <blobtree/io/file.h>
#include <blobtree/raymarch/render.h>

#include <png.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <vector>

namespace blobtree {

namespace {

unsigned char toSrgb8(float v) {
    float c = std::isfinite(v) ? std::min(std::max(v, 0.f), 1.f) : 0.f;
    float s = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f;
    return static_cast<unsigned char>(std::lround(s * 255));
}

/// libpng reports errors by longjmp: keep the setjmp in a frame with no state to clobber.
bool encode(png_structp png, png_infop info, FILE* f, const Image& image,
            std::vector<unsigned char>& row) {
    if (setjmp(png_jmpbuf(png)) != 0) return false;
    png_init_io(png, f);
    png_set_IHDR(png, info, png_uint_32(image.width), png_uint_32(image.height), 8,
                 PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_write_info(png, info);
    for (int y = 0; y < image.height; ++y) {
        for (int x = 0; x < 3 * image.width; ++x)
            row[std::size_t(x)] = toSrgb8(image.rgb[std::size_t(y) * 3 * image.width + x]);
        png_write_row(png, row.data());
    }
    png_write_end(png, nullptr);
    return true;
}

}  // namespace

void writePng(const Image& image, const std::string& path) {
    AtomicFile out(path);
    std::FILE* f = out.stream();
    std::vector<unsigned char> row(std::size_t(image.width) * 3);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    bool ok = png && info && encode(png, info, f, image, row);
    png_destroy_write_struct(png ? &png : nullptr, info ? &info : nullptr);
    if (!ok) throw IoError(path, path + ": writing the PNG failed", "writing the PNG failed");
    out.commit();
}

}  // namespace blobtree
