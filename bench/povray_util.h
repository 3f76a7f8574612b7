#pragma once
/// @file povray_util.h
/// Helpers of the benchmarks that run POV-Ray 3.7 on the same scene as blobtree: running a
/// command and capturing its output, POV-Ray's working directory and configuration, its
/// "Trace Time", and reading the binary PPM it writes with +FP.
///
/// The camera convention shared by both programs: POV-Ray's `right x*W/H up y direction z*kPlane`
/// is our pinhole camera with the vertical field of view 2 atan(0.5 / kPlane); POV-Ray is
/// left-handed, so our point (x, y, z) is its (x, y, -z).

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

namespace blobtree::bench {

/// POV-Ray's `direction` length: the image plane's distance for a plane one unit high.
constexpr double kPovPlane = 1.7;

/// Vertical field of view (degrees) of POV-Ray's camera with `direction z*kPovPlane`, `up y`.
inline double povFovDeg() { return 2 * std::atan(0.5 / kPovPlane) * 180 / 3.14159265358979323846; }

/// Runs @p cmd through the shell and returns its standard output.
inline std::string runCapture(const std::string& cmd) {
    std::string out;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return out;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
    return out;
}

/// Makes @p dir with a POV-Ray configuration under @p dir/home (file I/O unrestricted, no
/// shell-outs), so POV-Ray run with HOME=@p dir/home neither warns nor reads the user's.
inline void preparePovrayDir(const std::string& dir) {
    std::string cmd = "mkdir -p '" + dir + "/home/.povray/3.7'";
    if (std::system(cmd.c_str()) != 0) return;
    std::ofstream conf(dir + "/home/.povray/3.7/povray.conf");
    conf << "[File I/O Security]\nnone\n[Shellout Security]\nforbidden\n";
}

/// The POV-Ray command line that renders @p pov (in @p dir) to @p ppm: one thread (+WT1), no
/// antialiasing (-A), no display (-D), binary PPM (+FP), no pause, full quality; its log (stats
/// included) goes to standard output.
inline std::string povrayCommand(const std::string& dir, const std::string& pov,
                                 const std::string& ppm, int width, int height) {
    return "cd '" + dir + "' && HOME='" + dir + "/home' povray +I" + pov + " +O" + ppm + " +W" +
           std::to_string(width) + " +H" + std::to_string(height) + " -A -D +WT1 +FP -P +Q9 2>&1";
}

/// POV-Ray's "Trace Time:       0 hours  0 minutes  0 seconds (0.668 seconds)" in seconds, or
/// -1 if the log has none.
inline double povrayTraceTime(const std::string& log) {
    std::size_t k = log.find("Trace Time:");
    if (k == std::string::npos) return -1;
    std::size_t open = log.find('(', k);
    if (open == std::string::npos) return -1;
    return std::atof(log.c_str() + open + 1);
}

/// Reads a binary PPM (P6) written by POV-Ray with +FP.
inline bool readPpm(const std::string& path, int& w, int& h, std::vector<unsigned char>& rgb) {
    std::ifstream f(path, std::ios::binary);
    // Header tokens, skipping '#' comment lines (POV-Ray writes several)
    auto token = [&f](std::string& t) {
        while (f >> t) {
            if (t[0] != '#') return true;
            std::string rest;
            std::getline(f, rest);
        }
        return false;
    };
    std::string magic, sw, sh, sm;
    if (!token(magic) || magic != "P6" || !token(sw) || !token(sh) || !token(sm)) return false;
    w = std::atoi(sw.c_str());
    h = std::atoi(sh.c_str());
    f.get();
    rgb.resize(std::size_t(w) * h * 3);
    f.read(reinterpret_cast<char*>(rgb.data()), std::streamsize(rgb.size()));
    return bool(f);
}

}  // namespace blobtree::bench
