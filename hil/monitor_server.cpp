#include "hil/monitor_server.hpp"

#include <httplib.h>

#include <chrono>
#include <stdexcept>

namespace hc::hil {

struct MonitorServer::Impl {
  MonitorState& state;
  RecordControl record;
  httplib::Server server;
  std::thread thread;
  std::atomic<bool> running{false};
};

MonitorServer::MonitorServer(MonitorState& state, RecordControl record)
    : impl_(new Impl{state, std::move(record), {}, {}, {}}) {
  httplib::Server& s = impl_->server;
  size_t n = 0;
  const WebAsset* assets = monitor_assets(&n);
  for (size_t i = 0; i < n; ++i) {
    const WebAsset a = assets[i];
    auto serve = [a](const httplib::Request&, httplib::Response& res) {
      res.set_content(reinterpret_cast<const char*>(a.data), a.size, a.content_type);
      res.set_header("Cache-Control", "no-store");
    };
    s.Get(a.path, serve);
    if (std::string(a.path) == "/index.html") s.Get("/", serve);
  }
  Impl* im = impl_.get();
  s.Get("/state", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->state.snapshot().dump(), "application/json");
  });
  s.Get("/events", [im](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider("text/event-stream", [im](size_t, httplib::DataSink& sink) {
      // One event per 50 ms while the server runs and the client stays (write fails when it
      // goes): the page updates 20 times a second.
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!im->running.load()) return false;
      const std::string ev = "data: " + im->state.snapshot().dump() + "\n\n";
      return sink.write(ev.data(), ev.size());
    });
  });
  auto control = [im](bool start) {
    return [im, start](const httplib::Request&, httplib::Response& res) {
      const std::string err = im->record(start);
      nlohmann::json j = im->state.snapshot();
      j["error"] = err;
      res.status = err.empty() ? 200 : 409;
      res.set_content(j.dump(), "application/json");
    };
  };
  s.Post("/record/start", control(true));
  s.Post("/record/stop", control(false));
}

MonitorServer::~MonitorServer() {
  stop();
}

int MonitorServer::start(int port) {
  httplib::Server& s = impl_->server;
  const int bound =
      port == 0 ? s.bind_to_any_port("127.0.0.1") : (s.bind_to_port("127.0.0.1", port) ? port : -1);
  if (bound <= 0)
    throw std::runtime_error("monitor: cannot listen on 127.0.0.1:" + std::to_string(port) +
                             " (in use? give another --http-port, or 0 for any)");
  impl_->running = true;
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
  return bound;
}

void MonitorServer::stop() {
  if (!impl_) return;
  impl_->running = false;
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace hc::hil
