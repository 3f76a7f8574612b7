#pragma once
/// @file ply_format.h
/// The PLY header (elements, their properties and scalar types) and its binary scalars, for the
/// readers of PLY meshes and PLY particle files.

#include <blobtree/io/text_cursor.h>

#include <cstddef>
#include <cstdint>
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
std::size_t plySize(PlyType t);
inline bool plyIsFloat(PlyType t) { return t == PlyType::Float32 || t == PlyType::Float64; }
/// The binary value of type @p t at @p p (plySize(t) bytes), byte-swapped if @p swap.
double plyDecode(const char* p, PlyType t, bool swap);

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
