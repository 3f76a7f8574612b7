// Fuzz target: the CSV readers of `blobtree eval` (3 columns x,y,z) and `blobtree trace`
// (6 columns ox,oy,oz,dx,dy,dz), apps/cli_common.cpp parseCsvRows. The input is read both
// ways. Accepted input must give whole rows of finite numbers; refused input must give the
// InputError "NAME:LINE: ..." on one line. Anything else (another exception, a crash, a
// sanitizer report) is a finding.

#include <cli_common.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

[[noreturn]] void finding(const std::string& what) {
    std::fprintf(stderr, "fuzz_csv: %s\n", what.c_str());
    std::abort();
}

void readRows(const std::string& text, std::size_t columns, const char* columnNames) {
    const std::string name = "points.csv";
    std::vector<double> values;
    try {
        values = blobtree::cli::parseCsvRows(text, name, columns, columnNames);
    } catch (const blobtree::cli::InputError& e) {
        const std::string message = e.what();
        if (message.compare(0, name.size() + 1, name + ":") != 0)
            finding("the error does not name the input: " + message);
        if (message.find('\n') != std::string::npos)
            finding("the error is not one line: " + message);
        if (e.exitStatus() != 2) finding("the error's exit status is not 2: " + message);
        return;
    }
    if (values.size() % columns != 0)
        finding(std::to_string(values.size()) + " values are not whole rows of " +
                std::to_string(columns));
    for (double v : values)
        if (!std::isfinite(v)) finding("a value read is not finite");
    // Every row is on its own line: no more rows than lines
    std::size_t lines = 1;
    for (char c : text) lines += c == '\n' ? 1 : 0;
    if (values.size() / columns > lines)
        finding(std::to_string(values.size() / columns) + " rows from " + std::to_string(lines) +
                " lines");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    readRows(text, 3, "x,y,z");
    readRows(text, 6, "ox,oy,oz,dx,dy,dz");
    return 0;
}
