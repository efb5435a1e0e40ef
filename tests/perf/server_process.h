// armplan-server as a child process on a free loopback port, for the benchmarks that measure the
// service as a client sees it (load_bench, fault_campaign). The port comes from the server's
// "listening on HOST:PORT" line on stdout.
//
//   ServerProcess server;
//   if (!server.Start({"--sim", "--sim-speed", "2"})) ...;   // --config and --listen are added
//   auto channel = grpc::CreateChannel(server.address, grpc::InsecureChannelCredentials());
//   server.Stop();   // SIGTERM; false if it had to be killed
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace armplan::bench {

struct ServerProcess {
  pid_t pid = -1;
  std::string address;      //!< "127.0.0.1:PORT" once started.
  std::string stderr_path;  //!< Where the server's log goes; "" for our own stderr.

  //! Starts ARMPLAN_SERVER_BIN with the arm config, --listen 127.0.0.1:0 and `args`; false if it
  //! did not say where it listens within `timeout_s`.
  bool Start(const std::vector<std::string>& args = {}, double timeout_s = 30) {
    int out[2];
    if (pipe(out) != 0) return false;
    std::vector<std::string> argv = {ARMPLAN_SERVER_BIN, "--config",
                                     ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml",
                                     "--listen", "127.0.0.1:0"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (std::string& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    pid = fork();
    if (pid == 0) {
      dup2(out[1], STDOUT_FILENO);
      if (!stderr_path.empty()) {
        const int err = open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (err >= 0) dup2(err, STDERR_FILENO);
      }
      close(out[0]);
      close(out[1]);
      execv(cargv[0], cargv.data());
      _exit(127);
    }
    close(out[1]);
    std::string text;
    char buf[256];
    const auto give_up = std::chrono::steady_clock::now() +
                         std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
    while (text.find("listening on ") == std::string::npos ||
           text.find('\n', text.find("listening on ")) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          give_up - std::chrono::steady_clock::now());
      pollfd p{out[0], POLLIN, 0};
      if (left.count() <= 0 || poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
      const ssize_t n = read(out[0], buf, sizeof buf);
      if (n <= 0) break;
      text.append(buf, static_cast<std::size_t>(n));
    }
    close(out[0]);
    const auto at = text.find("listening on ");
    if (at == std::string::npos || text.find('\n', at) == std::string::npos) {
      Stop();
      return false;
    }
    address = text.substr(at + 13, text.find('\n', at) - at - 13);
    return true;
  }

  //! VmRSS of the server [MB], 0 if it cannot be read.
  double RssMb() const {
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(status, line)) {
      if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
    }
    return 0;
  }

  //! SIGTERM, then waits up to `timeout_s`; SIGKILL after that. True if it exited by itself.
  bool Stop(double timeout_s = 10) {
    if (pid <= 0) return true;
    kill(pid, SIGTERM);
    int status = 0;
    bool exited = false;
    for (int i = 0; i < static_cast<int>(timeout_s * 100); ++i) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!exited) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
    pid = -1;
    return exited;
  }
};

}  // namespace armplan::bench
