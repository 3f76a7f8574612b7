/// The `blobtree` command line: `blobtree SUBCOMMAND SCENE.json [options]`.
/// Exit status 0 on success, 2 for bad input or usage, 1 for an internal failure; every
/// error is one line on standard error.

#include <iostream>

#include "cli_common.h"

namespace {

/// The message on one line.
std::string oneLine(std::string s) {
    for (char& c : s) {
        if (c == '\n' || c == '\r') c = ' ';
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}

int report(const std::string& message, int status) {
    std::cerr << "blobtree: " << oneLine(message) << std::endl;
    return status;
}

/// The message of @p e on standard error: an invalid argument prefixed by its field, an
/// internal error marked as such.
std::string messageOf(const blobtree::Error& e) {
    if (auto* invalid = dynamic_cast<const blobtree::InvalidArgument*>(&e)) {
        return invalid->message();
    }
    if (e.kind() == blobtree::ErrorKind::Internal) {
        return std::string("internal error: ") + e.what();
    }
    return e.what();
}

}  // namespace

int main(int argc, char** argv) {
    using namespace blobtree;
    using namespace blobtree::cli;
    try {
        CLI::App app{"Implicit-surface modeling with the BlobTree.", "blobtree"};
        app.require_subcommand(1);
        app.set_version_flag("--version", std::string(BLOBTREE_VERSION_STRING));
        app.footer("Exit status: 0 success, 2 bad input or usage, 1 internal failure.");
        std::vector<Subcommand> commands;
        addInfoCommand(app, commands);
        addEvalCommand(app, commands);
        addTraceCommand(app, commands);
        addRenderCommand(app, commands);
        addMeshCommand(app, commands);
        addSampleCommand(app, commands);
        addVerifyCommand(app, commands);
        try {
            app.parse(argc, argv);
        } catch (const CLI::ParseError& e) {
            if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
            return report(std::string(e.what()) + " (see blobtree --help)", kExitBadInput);
        }
        for (Subcommand& c : commands) {
            if (c.app->parsed()) return c.run();
        }
        return report("no subcommand given (see blobtree --help)", kExitBadInput);
    } catch (const Error& e) {  // SceneError, InputError, IoError, InvalidArgument, ...
        return report(messageOf(e), e.exitStatus());
    } catch (const std::bad_alloc&) {
        return report("out of memory", kExitInternal);
    } catch (const std::exception& e) {
        return report(std::string("internal error: ") + e.what(), kExitInternal);
    }
}
