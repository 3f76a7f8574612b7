#pragma once
// Running the `blobtree` command line as a separate process in a temporary directory, for the
// tests of tests/apps.

#include <dirent.h>
#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace blobtree::clitest {

/// A fresh directory under /tmp, removed with its files at the end of the test.
class TempDir {
  public:
    TempDir() {
        std::string pattern = "/tmp/blobtree_cli_XXXXXX";
        REQUIRE(::mkdtemp(pattern.data()));
        m_path = pattern;
    }
    ~TempDir() { std::system(("rm -rf '" + m_path + "'").c_str()); }
    std::string file(const std::string& name) const { return m_path + "/" + name; }
    const std::string& path() const { return m_path; }
    void write(const std::string& name, const std::string& text) const {
        std::ofstream(file(name), std::ios::binary) << text;
    }
    std::vector<std::string> entries() const {
        std::vector<std::string> names;
        if (DIR* d = ::opendir(m_path.c_str())) {
            while (dirent* e = ::readdir(d)) {
                std::string n = e->d_name;
                if (n != "." && n != "..") names.push_back(n);
            }
            ::closedir(d);
        }
        std::sort(names.begin(), names.end());
        return names;
    }

  private:
    std::string m_path;
};

struct Result {
    int status = -1;  ///< the exit status; -1 if the process did not exit
    std::string out;
    std::string err;
    int signal = 0;  ///< the signal that ended the process, 0 if it exited
};

inline std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

inline bool exists(const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0;
}

/// Runs `ENV 'EXE' ARGS` through the shell in @p dir with @p input on standard input (@p env:
/// variable assignments, e.g. "BLOBTREE_PLUGIN_DIR=/x", or empty).
inline Result runProgram(const TempDir& dir, const std::string& env, const std::string& exe,
                         const std::string& args, const std::string& input = "") {
    std::string in = dir.path() + "/.stdin", out = dir.path() + "/.stdout",
                err = dir.path() + "/.stderr";
    std::ofstream(in, std::ios::binary) << input;
    std::string cmd = "cd '" + dir.path() + "' && " + env + " '" + exe + "' " + args + " < '" + in +
                      "' > '" + out + "' 2> '" + err + "'";
    int raw = std::system(cmd.c_str());
    Result r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = readFile(out);
    r.err = readFile(err);
    std::remove(in.c_str());
    std::remove(out.c_str());
    std::remove(err.c_str());
    return r;
}

/// Runs `blobtree ARGS` in @p dir with @p input on standard input.
inline Result run(const TempDir& dir, const std::string& args, const std::string& input = "") {
    return runProgram(dir, "", BLOBTREE_EXE, args, input);
}

/// Exactly one line on standard error.
inline bool oneLine(const std::string& err) {
    return !err.empty() && err.back() == '\n' && err.find('\n') == err.size() - 1;
}

/// How spawn() starts a child process.
struct SpawnOptions {
    std::string dir;                ///< working directory
    std::vector<std::string> args;  ///< arguments after the executable
    std::string exe = BLOBTREE_EXE;
    std::string input;  ///< written to the child's standard input (a pipe), which is then closed
    /// Standard output: a pipe read into Result::out; a pipe whose reading end is closed before
    /// the child starts (writes fail with EPIPE or raise SIGPIPE); /dev/full (writes fail with
    /// ENOSPC).
    enum class Stdout { Pipe, ClosedPipe, DevFull } stdoutTo = Stdout::Pipe;
    /// Standard error on the slave side of a pseudo-terminal (raw mode: no "\n" -> "\r\n"),
    /// read into Result::err; otherwise a pipe.
    bool stderrTerminal = false;
    long long fileSizeLimit =
        -1;  ///< RLIMIT_FSIZE in bytes (SIGXFSZ ignored: write() fails with EFBIG)
    bool ignoreSigpipe = false;  ///< SIGPIPE ignored: writes to a closed pipe fail with EPIPE
    int uid = -1;                ///< setgid/setuid to this id before exec (needs root)
    /// Runs in the child after fork, before the limits and exec (e.g. to enter namespaces);
    /// false makes the child exit with status 126.
    std::function<bool()> inChild;
};

/// A running child process and the parent's ends of its standard streams.
struct Child {
    pid_t pid = -1;
    int in = -1, out = -1, err = -1;
    std::string input;
    std::size_t written = 0;
};

namespace detail {

inline void setCloexec(int fd) { ::fcntl(fd, F_SETFD, FD_CLOEXEC); }

/// Restores the default disposition of every signal that the test runner may have changed.
inline void defaultSignals() {
    for (int sig : {SIGPIPE, SIGXFSZ, SIGINT, SIGTERM, SIGCHLD}) ::signal(sig, SIG_DFL);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
}

}  // namespace detail

/// Starts the process that @p o describes. The child's failures to set itself up exit 126 (and
/// 127 when exec fails).
inline Child spawn(const SpawnOptions& o) {
    int inPipe[2], outPipe[2] = {-1, -1}, errPipe[2];
    REQUIRE(::pipe(inPipe) == 0);
    if (o.stdoutTo != SpawnOptions::Stdout::DevFull) REQUIRE(::pipe(outPipe) == 0);
    int master = -1, slave = -1;
    if (o.stderrTerminal) {
        REQUIRE(::openpty(&master, &slave, nullptr, nullptr, nullptr) == 0);
        termios t{};
        REQUIRE(::tcgetattr(slave, &t) == 0);
        ::cfmakeraw(&t);
        REQUIRE(::tcsetattr(slave, TCSANOW, &t) == 0);
        errPipe[0] = master;
        errPipe[1] = slave;
    } else {
        REQUIRE(::pipe(errPipe) == 0);
    }
    if (o.stdoutTo == SpawnOptions::Stdout::ClosedPipe) {
        ::close(outPipe[0]);
        outPipe[0] = -1;
    }
    std::vector<std::string> argStrings{o.exe};
    argStrings.insert(argStrings.end(), o.args.begin(), o.args.end());
    std::vector<char*> argv;
    for (std::string& a : argStrings) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::fflush(nullptr);
    pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        detail::defaultSignals();
        int outFd = outPipe[1];
        if (o.stdoutTo == SpawnOptions::Stdout::DevFull) outFd = ::open("/dev/full", O_WRONLY);
        if (::dup2(inPipe[0], 0) < 0 || outFd < 0 || ::dup2(outFd, 1) < 0 ||
            ::dup2(errPipe[1], 2) < 0)
            ::_exit(126);
        for (int fd : {inPipe[0], inPipe[1], outPipe[0], outPipe[1], errPipe[0], errPipe[1]}) {
            if (fd > 2) ::close(fd);
        }
        if (o.stderrTerminal) {
            ::setsid();
            ::ioctl(2, TIOCSCTTY, 0);
        }
        if (o.inChild && !o.inChild()) ::_exit(126);
        if (!o.dir.empty() && ::chdir(o.dir.c_str()) != 0) ::_exit(126);
        if (o.fileSizeLimit >= 0) {
            ::signal(SIGXFSZ, SIG_IGN);
            rlimit lim{rlim_t(o.fileSizeLimit), rlim_t(o.fileSizeLimit)};
            if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(126);
        }
        if (o.ignoreSigpipe) ::signal(SIGPIPE, SIG_IGN);
        if (o.uid >= 0) {
            gid_t gid = gid_t(o.uid);
            if (::setgroups(1, &gid) != 0 || ::setgid(gid) != 0 || ::setuid(uid_t(o.uid)) != 0)
                ::_exit(126);
        }
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    ::close(inPipe[0]);
    if (outPipe[1] >= 0) ::close(outPipe[1]);
    ::close(errPipe[1]);
    Child c;
    c.pid = pid;
    c.in = inPipe[1];
    c.out = outPipe[0];
    c.err = errPipe[0];
    c.input = o.input;
    for (int fd : {c.in, c.out, c.err}) {
        if (fd >= 0) {
            detail::setCloexec(fd);
            ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
        }
    }
    if (c.input.empty()) {
        ::close(c.in);
        c.in = -1;
    }
    return c;
}

/// Called by finish() about every millisecond while the child runs, with what it has written
/// so far (e.g. to kill it at a chosen moment).
using Watch = std::function<void(const Child&, const Result&)>;

/// Feeds the child's standard input, collects its output and waits for it to end. A child
/// still running after @p timeoutSeconds is killed (the test fails: Result::signal is SIGKILL
/// and the failure is reported).
inline Result finish(Child& c, double timeoutSeconds = 120, const Watch& watch = {}) {
    Result r;
    auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeoutSeconds);
    bool timedOut = false;
    char buf[1 << 16];
    while (c.in >= 0 || c.out >= 0 || c.err >= 0) {
        pollfd fds[3];
        int n = 0;
        for (int fd : {c.in, c.out, c.err}) {
            if (fd >= 0) fds[n++] = pollfd{fd, short(fd == c.in ? POLLOUT : POLLIN), 0};
        }
        int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(
                           deadline - std::chrono::steady_clock::now())
                           .count());
        if (left <= 0) {
            timedOut = true;
            break;
        }
        int ready = ::poll(fds, nfds_t(n), std::min(left, watch ? 1 : 1000));
        if (ready < 0 && errno != EINTR) break;
        if (watch) watch(c, r);
        for (int i = 0; i < n; ++i) {
            if (fds[i].revents == 0) continue;
            int fd = fds[i].fd;
            if (fd == c.in) {
                ssize_t w = ::write(fd, c.input.data() + c.written, c.input.size() - c.written);
                if (w > 0) c.written += std::size_t(w);
                if (w < 0 && errno != EAGAIN && errno != EINTR) c.written = c.input.size();
                if (c.written == c.input.size()) {
                    ::close(c.in);
                    c.in = -1;
                }
                continue;
            }
            ssize_t got = ::read(fd, buf, sizeof buf);
            if (got > 0) {
                (fd == c.out ? r.out : r.err).append(buf, std::size_t(got));
            } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
                // EOF (EIO on a pseudo-terminal whose slave side is closed)
                ::close(fd);
                (fd == c.out ? c.out : c.err) = -1;
            }
        }
    }
    for (int* fd : {&c.in, &c.out, &c.err}) {
        if (*fd >= 0) ::close(*fd);
        *fd = -1;
    }
    if (timedOut) ::kill(c.pid, SIGKILL);
    int raw = 0;
    while (true) {
        pid_t w = ::waitpid(c.pid, &raw, WNOHANG);
        if (w == c.pid || (w < 0 && errno != EINTR)) break;
        if (!timedOut && std::chrono::steady_clock::now() >= deadline) {
            timedOut = true;
            ::kill(c.pid, SIGKILL);
        }
        if (watch) watch(c, r);
        ::usleep(1000);
    }
    if (WIFEXITED(raw)) r.status = WEXITSTATUS(raw);
    if (WIFSIGNALED(raw)) r.signal = WTERMSIG(raw);
    if (timedOut)
        FAIL_CHECK("the child process was still running after " << timeoutSeconds << " s");
    c.pid = -1;
    return r;
}

/// spawn() then finish().
inline Result runChild(const SpawnOptions& o, double timeoutSeconds = 120) {
    Child c = spawn(o);
    return finish(c, timeoutSeconds);
}

}  // namespace blobtree::clitest
