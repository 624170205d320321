// MonitorServer: the monitor's web page on 127.0.0.1 (docs/monitor.md), served by Debian's
// cpp-httplib. GET / and the page's assets (web/monitor/, embedded in the binary at build time:
// no file is read at run time, nothing is fetched from outside); GET /state, one snapshot as
// JSON; GET /events, the snapshots as server-sent events every 50 ms (20 a second); POST
// /record/start and /record/stop, which ask the monitor's frame loop to start or stop a
// recording (hil/recording.hpp) and answer the snapshot after it.
#ifndef HC_HIL_MONITOR_SERVER_HPP
#define HC_HIL_MONITOR_SERVER_HPP

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "hil/monitor.hpp"

namespace hc::hil {

// One embedded asset (generated from web/monitor/ by cmake/embed_assets.cmake).
struct WebAsset {
  const char* path;  // "/monitor.js"
  const char* content_type;
  const unsigned char* data;
  unsigned long size;
};
// The monitor page's assets; "/index.html" is served at "/".
const WebAsset* monitor_assets(size_t* count);

class MonitorServer {
 public:
  // record(true) starts a recording, record(false) stops it; they return an error text or "".
  using RecordControl = std::function<std::string(bool start)>;
  MonitorServer(MonitorState& state, RecordControl record);
  ~MonitorServer();
  // Binds 127.0.0.1:port (0: any free port) and serves on a thread of its own; returns the port.
  // Throws std::runtime_error if the port cannot be bound.
  int start(int port);
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hc::hil

#endif  // HC_HIL_MONITOR_SERVER_HPP
