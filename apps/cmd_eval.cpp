/// `blobtree eval SCENE --points FILE`: the field and its gradient at points read as CSV.
///
/// Input: one point "x,y,z" per line, read by parseCsvRows (a header line and blank lines are
/// skipped, a malformed line is refused with FILE:LINE).
/// Output: the header "value,gx,gy,gz", then one row per point with 17 significant digits.

#include <algorithm>
#include <memory>

#include "cli_common.h"

namespace blobtree::cli {

namespace {

struct EvalOptions {
    std::string scene;
    std::string points;
    std::string output = "-";
    std::string gradient = "analytic";
};

int runEval(const EvalOptions& opt) {
    if (opt.scene == "-" && opt.points == "-") {
        throw InputError("the scene and --points cannot both be read from standard input");
    }
    Scene scene = loadSceneArgument(opt.scene);
    std::vector<double> rows =
        parseCsvRows(readInput(opt.points), displayName(opt.points), 3, "x,y,z");
    std::vector<Vec3> points;
    points.reserve(rows.size() / 3);
    for (std::size_t i = 0; i + 2 < rows.size(); i += 3) {
        points.emplace_back(rows[i], rows[i + 1], rows[i + 2]);
    }
    Program program = compileScene(scene, opt.scene);
    Evaluator evaluator(program);
    bool central = opt.gradient == "central";

    OutputFile out(opt.output);
    std::string buffer = "value,gx,gy,gz\n";
    constexpr std::size_t kBatch = 4096;
    std::vector<Real> values(kBatch);
    std::vector<Vec3> gradients(kBatch);
    for (std::size_t start = 0; start < points.size(); start += kBatch) {
        std::size_t n = std::min(kBatch, points.size() - start);
        if (central) {
            for (std::size_t i = 0; i < n; ++i) {
                values[i] = evaluator.value(points[start + i]);
                gradients[i] = evaluator.centralGradient(points[start + i]);
            }
        } else {
            evaluator.valuesAndGradients(points.data() + start, n, values.data(), gradients.data());
        }
        for (std::size_t i = 0; i < n; ++i) {
            appendReal17(buffer, values[i]);
            appendReal17Columns(buffer, gradients[i]);
            buffer += '\n';
        }
        out.write(buffer);
        buffer.clear();
    }
    out.write(buffer);
    out.commit();
    return kExitOk;
}

}  // namespace

void addEvalCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<EvalOptions>();
    CLI::App* sub = parent.add_subcommand(
        "eval", "Evaluate the field and its gradient at points read from a CSV file");
    sub->footer(
        "Input: one point x,y,z per line; blank lines are skipped; the first line is skipped as "
        "a header if none of its fields is a number; any other malformed line is refused "
        "(FILE:LINE). Output: CSV with the header value,gx,gy,gz and 17 significant digits; an "
        "output file is written only on success.");
    addSceneArgument(*sub, opt->scene);
    sub->add_option("--points,-p", opt->points, "CSV file of points x,y,z; - reads standard input")
        ->required();
    sub->add_option("-o,--output", opt->output,
                    "Output CSV file (default: standard output); written only on success");
    sub->add_option("--gradient", opt->gradient,
                    "analytic (default): the exact gradient; central: central differences with "
                    "a step scaled to the scene")
        ->check(CLI::IsMember({"analytic", "central"}));
    commands.push_back(Subcommand{sub, [opt] { return runEval(*opt); }});
}

}  // namespace blobtree::cli
