#include "file_util.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace blobtree::detail {

void writeFileAtomically(const std::string& path, const std::string& data) {
    std::string pattern = path + ".tmp.XXXXXX";
    std::vector<char> name(pattern.begin(), pattern.end());
    name.push_back('\0');
    int fd = ::mkstemp(name.data());
    if (fd < 0) {
        throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
    }
    std::string tmp(name.data());
    auto failWith = [&](int err) {
        ::unlink(tmp.c_str());
        throw std::runtime_error("cannot write " + path + ": " + std::strerror(err));
    };
    std::size_t done = 0;
    while (done < data.size()) {
        ssize_t n = ::write(fd, data.data() + done, data.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            int err = errno;
            ::close(fd);
            failWith(err);
        }
        done += static_cast<std::size_t>(n);
    }
    // mkstemp makes the file 0600: give it the mode a plain open would (0666 less umask)
    mode_t mask = ::umask(0);
    ::umask(mask);
    (void)::fchmod(fd, 0666 & ~mask);
    if (::close(fd) != 0) failWith(errno);
    if (std::rename(tmp.c_str(), path.c_str()) != 0) failWith(errno);
}

}  // namespace blobtree::detail
