#pragma once
// fmloc serve: an HTTP/1.1 service over the public API (docs/serve.md). One Localizer per set of
// query options (the model loaded once each, shared by every request), trajectories that robots
// stream frames into, Server-Sent Events of every localization and a page that draws them.
#include <memory>

#include "fmloc/fmloc.hpp"

namespace fmloc::serve {

class Server {
 public:
  // Loads the model, reads the token and binds the address. Throws fmloc::Error for options out of
  // range, a token file that cannot be read or is empty, an address beyond loopback without a
  // token, or one that cannot be bound.
  Server(const Map& map, const LocalizerOptions& localizer, const ServeOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const;  // the port bound (the one picked for port 0)
  // Answers requests until stop(): stops accepting, finishes the requests in flight, ends the
  // event streams, then returns.
  void run();
  void stop();  // from any thread

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Throws fmloc::Error for options out of range, a listen address that is not HOST:PORT, or one
// beyond loopback without a token file: what the server refuses before anything is loaded.
void check_serve_options(const ServeOptions& options);

// Runs the server until SIGTERM or SIGINT, then stops it; those signals must be blocked in every
// thread (block_stop_signals, before any thread starts).
void run_until_signal(Server& server);
void block_stop_signals();

}  // namespace fmloc::serve
