/// `blobtree trace SCENE --rays FILE`: the first hit of each ray with t > 0.
///
/// Input: one ray "ox,oy,oz,dx,dy,dz" per line (parseCsvRows rules); directions need not be
/// unit length and t is reported in units of the direction as given.
/// Output: the header "hit,t,px,py,pz,nx,ny,nz", one row per ray: hit 1 with the hit's t,
/// point and outward unit normal (17 significant digits), or hit 0 with the other columns
/// empty.

#include <blobtree/raymarch/blob_intersector.h>

#include <memory>

#include "cli_common.h"

namespace blobtree::cli {

namespace {

struct TraceOptions {
    std::string scene;
    std::string rays;
    std::string output = "-";
    std::string normals = "central";
    double tolerance = 1e-12;
    std::string method = "auto";
};

int runTrace(const TraceOptions& opt) {
    if (opt.scene == "-" && opt.rays == "-")
        throw InputError("the scene and --rays cannot both be read from standard input");
    if (!(opt.tolerance > 0 && opt.tolerance < 1))
        throw InputError("--tolerance must be in (0, 1)");
    Scene scene = loadSceneArgument(opt.scene);
    std::vector<double> rows =
        parseCsvRows(readInput(opt.rays), displayName(opt.rays), 6, "ox,oy,oz,dx,dy,dz");
    std::vector<Ray> rays;
    for (std::size_t i = 0; i + 5 < rows.size(); i += 6) {
        Ray r(Vec3(rows[i], rows[i + 1], rows[i + 2]), Vec3(rows[i + 3], rows[i + 4], rows[i + 5]));
        if (!(r.d.squaredNorm() > 0))
            throw InputError(displayName(opt.rays) + ": ray " + std::to_string(i / 6 + 1) +
                             ": the direction is zero");
        rays.push_back(r);
    }
    Program program = compileScene(scene, opt.scene);
    IntersectOptions io;
    io.analyticNormals = opt.normals == "analytic";
    io.tolerance = opt.tolerance;
    io.method = intersectMethodFromName(opt.method);
    BlobIntersector bi(program, io);

    OutputFile out(opt.output);
    std::string buffer = "hit,t,px,py,pz,nx,ny,nz\n";
    for (const Ray& r : rays) {
        BlobHit h;
        if (bi.closestHit(r, 0, kInfinity, h)) {
            buffer += "1,";
            appendReal17(buffer, h.t);
            appendReal17Columns(buffer, h.p);
            appendReal17Columns(buffer, h.n);
            buffer += '\n';
        } else {
            buffer += "0,,,,,,,\n";
        }
        if (buffer.size() > (1 << 16)) {
            out.write(buffer);
            buffer.clear();
        }
    }
    out.write(buffer);
    out.commit();
    return kExitOk;
}

}  // namespace

void addTraceCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<TraceOptions>();
    CLI::App* sub = parent.add_subcommand("trace", "First hit of rays read from a CSV file");
    sub->footer(
        "Input: one ray ox,oy,oz,dx,dy,dz per line (the direction need not be unit length; t is "
        "in its units). Output: CSV with the header hit,t,px,py,pz,nx,ny,nz: hit is 1 with the "
        "first hit with t > 0 and its outward unit normal, or 0 with the other columns empty. "
        "Numbers have 17 significant digits; an output file is written only on success.");
    addSceneArgument(*sub, opt->scene);
    sub->add_option("--rays,-r", opt->rays, "CSV file of rays; - reads standard input")->required();
    sub->add_option("-o,--output", opt->output,
                    "Output CSV file (default: standard output); written only on success");
    sub->add_option("--normals", opt->normals,
                    "central (default): central differences with a step scaled to the scene; "
                    "analytic: the exact gradient")
        ->check(CLI::IsMember({"analytic", "central"}));
    sub->add_option("--tolerance", opt->tolerance,
                    "Hits are refined to this fraction of the scene's size (default 1e-12)");
    addMethodOption(*sub, opt->method);
    commands.push_back(Subcommand{sub, [opt] { return runTrace(*opt); }});
}

}  // namespace blobtree::cli
