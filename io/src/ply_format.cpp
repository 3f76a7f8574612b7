#include <blobtree/io/ply_format.h>

#include <algorithm>
#include <cstring>
#include <utility>

namespace blobtree {

bool plyType(std::string_view name, PlyType& type) {
    static const std::pair<const char*, PlyType> kNames[] = {
        {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
        {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
        {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
        {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
        {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
        {"float64", PlyType::Float64}};
    for (const auto& entry : kNames) {
        if (name == entry.first) {
            type = entry.second;
            return true;
        }
    }
    return false;
}

/// Parses the header at the start of @p text and leaves the cursor at the body.
PlyHeader readPlyHeader(TextCursor& text, const std::string& name) {
    PlyHeader header;
    if (text.wordOnLine() != "ply" || !text.atLineEnd())
        throwFileError(name, "line 1: not a PLY file (no 'ply' line)");
    text.nextLine();
    bool format = false;
    auto bad = [&](const std::string& reason) { text.error("PLY header: " + reason); };
    while (true) {
        if (text.atEnd()) bad("no end_header line");
        std::string_view key = text.wordOnLine();
        if (key == "end_header") {
            text.nextLine();
            break;
        }
        if (key == "format") {
            std::string_view enc = text.wordOnLine();
            if (enc == "ascii") {
                header.encoding = PlyEncoding::Ascii;
            } else if (enc == "binary_little_endian") {
                header.encoding = PlyEncoding::BinaryLittle;
            } else if (enc == "binary_big_endian") {
                header.encoding = PlyEncoding::BinaryBig;
            } else {
                bad("unknown format '" + std::string(enc) + "'");
            }
            if (text.wordOnLine() != "1.0") bad("unknown format version");
            format = true;
        } else if (key == "element") {
            PlyElement e;
            e.name = std::string(text.wordOnLine());
            if (e.name.empty()) bad("element without a name");
            long long count = text.integer("an element count");
            if (count < 0) bad("negative element count");
            e.count = std::uint64_t(count);
            header.elements.push_back(std::move(e));
        } else if (key == "property") {
            if (header.elements.empty()) bad("property before any element");
            PlyProperty p;
            std::string_view type = text.wordOnLine();
            if (type == "list") {
                p.list = true;
                std::string_view countType = text.wordOnLine();
                if (!plyType(countType, p.countType) || plyIsFloat(p.countType))
                    bad("bad list count type '" + std::string(countType) + "'");
                type = text.wordOnLine();
            }
            if (!plyType(type, p.type)) bad("unknown property type '" + std::string(type) + "'");
            p.name = std::string(text.wordOnLine());
            if (p.name.empty()) bad("property without a name");
            header.elements.back().properties.push_back(std::move(p));
        } else if (key != "comment" && key != "obj_info" && !key.empty()) {
            bad("unknown keyword '" + std::string(key) + "'");
        }
        text.nextLine();
    }
    if (!format) bad("no format line");
    return header;
}

}  // namespace blobtree
