#pragma once
/// @file ply_format.h
/// The PLY header (elements, their properties and scalar types) and its binary scalars, for the
/// readers of PLY meshes and PLY particle files.

#include <blobtree/io/text_cursor.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

namespace blobtree {

/// A PLY scalar type; the names char, uchar, short, ushort, int, uint, float, double and their
/// aliases int8, uint8, int16, uint16, int32, uint32, float32, float64.
enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

/// The type named @p name; false for any other name.
bool plyType(std::string_view name, PlyType& type);
/// Bytes of one binary value of @p t.
inline std::size_t plySize(PlyType t) {
    switch (t) {
        case PlyType::Int8:
        case PlyType::UInt8:
            return 1;
        case PlyType::Int16:
        case PlyType::UInt16:
            return 2;
        case PlyType::Int32:
        case PlyType::UInt32:
        case PlyType::Float32:
            return 4;
        case PlyType::Float64:
            return 8;
    }
    return 1;
}
inline bool plyIsFloat(PlyType t) { return t == PlyType::Float32 || t == PlyType::Float64; }

namespace detail {
template <typename T>
T plyLoad(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return v;
}
}  // namespace detail

/// The binary value of type @p type at @p p (plySize(type) bytes), byte-swapped if @p swap.
inline double plyDecode(const char* p, PlyType type, bool swap) {
    unsigned char b[8];
    const std::size_t size = plySize(type);
    std::memcpy(b, p, size);
    if (swap) std::reverse(b, b + size);
    switch (type) {
        case PlyType::Int8:
            return double(static_cast<std::int8_t>(b[0]));
        case PlyType::UInt8:
            return double(b[0]);
        case PlyType::Int16:
            return double(detail::plyLoad<std::int16_t>(b));
        case PlyType::UInt16:
            return double(detail::plyLoad<std::uint16_t>(b));
        case PlyType::Int32:
            return double(detail::plyLoad<std::int32_t>(b));
        case PlyType::UInt32:
            return double(detail::plyLoad<std::uint32_t>(b));
        case PlyType::Float32:
            return double(detail::plyLoad<float>(b));
        case PlyType::Float64:
            return detail::plyLoad<double>(b);
    }
    return 0;
}

struct PlyProperty {
    std::string name;
    bool list = false;
    PlyType countType = PlyType::UInt8;
    PlyType type = PlyType::Float32;
};

struct PlyElement {
    std::string name;
    std::uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

enum class PlyEncoding { Ascii, BinaryLittle, BinaryBig };

struct PlyHeader {
    PlyEncoding encoding = PlyEncoding::Ascii;
    std::vector<PlyElement> elements;
};

/// Parses the header at the start of @p text ("ply", "format ENCODING 1.0", "element",
/// "property", "comment", "obj_info", "end_header") and leaves the cursor at the body. Throws
/// IoError "NAME: line L: PLY header: REASON" (an unknown property type among them).
PlyHeader readPlyHeader(TextCursor& text, const std::string& name);

}  // namespace blobtree
