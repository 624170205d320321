#include "hil/fault_transport.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "firmware/core/protocol.hpp"

namespace hc::hil {

namespace {

// p in [0, 1] as a threshold on a uniform 64-bit draw: P(draw < t) = p (t saturates at 2^64-1).
uint64_t threshold(double p) {
  if (p <= 0.0) return 0;
  if (p >= 1.0) return UINT64_MAX;
  return static_cast<uint64_t>(std::ldexp(p, 64));
}

void check_p(double p, const char* name) {
  if (!(p >= 0.0 && p <= 1.0))
    throw std::invalid_argument(std::string("fault probability ") + name + " must be in [0, 1]");
}

}  // namespace

const char* fault_kind_name(FaultKind k) {
  switch (k) {
    case FaultKind::Drop:
      return "drop";
    case FaultKind::Flip:
      return "flip";
    case FaultKind::Insert:
      return "insert";
    case FaultKind::Duplicate:
      return "duplicate";
    case FaultKind::Stall:
      return "stall";
    case FaultKind::Disconnect:
      return "disconnect";
  }
  return "?";
}

FaultTransport::FaultTransport(std::unique_ptr<Transport> inner, const FaultConfig& config)
    : inner_(std::move(inner)),
      cfg_(config),
      rng_write_(config.seed, 0),
      rng_read_(config.seed, 1),
      rng_stall_(config.seed, 2) {
  if (!inner_) throw std::invalid_argument("FaultTransport: no inner transport");
  check_p(cfg_.p_drop, "drop");
  check_p(cfg_.p_flip, "flip");
  check_p(cfg_.p_insert, "insert");
  check_p(cfg_.p_duplicate, "duplicate");
  check_p(cfg_.p_stall, "stall");
  const double sum = cfg_.p_drop + cfg_.p_flip + cfg_.p_insert + cfg_.p_duplicate;
  if (sum > 1.0) throw std::invalid_argument("fault probabilities per byte sum to more than 1");
  t_drop_ = threshold(cfg_.p_drop);
  t_flip_ = threshold(cfg_.p_drop + cfg_.p_flip);
  t_insert_ = threshold(cfg_.p_drop + cfg_.p_flip + cfg_.p_insert);
  t_dup_ = threshold(sum);
  t_stall_ = threshold(cfg_.p_stall);
}

size_t FaultTransport::mangle(const uint8_t* data, size_t n, bool written,
                              std::vector<uint8_t>& out) {
  const bool faulty =
      byte_faults_ && (cfg_.direction == FaultConfig::Direction::Both ||
                       written == (cfg_.direction == FaultConfig::Direction::Write));
  prng::Xoshiro256ss& rng = written ? rng_write_ : rng_read_;
  uint64_t& off = offset_[written ? 0 : 1];
  std::lock_guard<std::mutex> l(mu_);
  for (size_t i = 0; i < n; ++i) {
    if (cfg_.disconnect_after && counts_.written_in + counts_.read_in >= cfg_.disconnect_after) {
      counts_.disconnected = true;
      events_.push_back(FaultEvent{FaultKind::Disconnect, written, off, data[i], 0, 0});
      return i;
    }
    const uint8_t b = data[i];
    (written ? counts_.written_in : counts_.read_in)++;
    FaultEvent e{FaultKind::Drop, written, off++, b, b, 0};
    const uint64_t u = faulty ? rng.next() : UINT64_MAX;
    const size_t before = out.size();
    if (faulty && u < t_drop_) {
      ++counts_.drop;
      events_.push_back(e);
    } else if (faulty && u < t_flip_) {
      e.kind = FaultKind::Flip;
      e.bit = static_cast<uint8_t>(rng.next() & 7u);
      e.result = static_cast<uint8_t>(b ^ (1u << e.bit));
      out.push_back(e.result);
      ++counts_.flip;
      events_.push_back(e);
    } else if (faulty && u < t_insert_) {
      e.kind = FaultKind::Insert;
      e.result = static_cast<uint8_t>(rng.next() & 0xFFu);
      out.push_back(e.result);
      out.push_back(b);
      ++counts_.insert;
      events_.push_back(e);
    } else if (faulty && u < t_dup_) {
      e.kind = FaultKind::Duplicate;
      out.push_back(b);
      out.push_back(b);
      ++counts_.duplicate;
      events_.push_back(e);
    } else {
      out.push_back(b);
    }
    (written ? counts_.written_out : counts_.read_out) += out.size() - before;
  }
  return n;
}

void FaultTransport::maybe_stall() {
  if (t_stall_ == 0) return;
  bool stall = false;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (rng_stall_.next() < t_stall_) {
      stall = true;
      ++counts_.stall;
      events_.push_back(
          FaultEvent{FaultKind::Stall, true, counts_.written_in + counts_.read_in, 0, 0, 0});
    }
  }
  if (stall) std::this_thread::sleep_for(cfg_.stall);
}

void FaultTransport::check_open() const {
  std::lock_guard<std::mutex> l(mu_);
  if (counts_.disconnected)
    throw TransportClosed(inner_->description() + ": disconnected (injected fault)");
}

void FaultTransport::write(const uint8_t* data, size_t n) {
  check_open();
  if (cfg_.write_delay.count() > 0) std::this_thread::sleep_for(cfg_.write_delay);
  maybe_stall();
  std::vector<uint8_t> out;
  out.reserve(n + n / 8 + 1);
  const size_t used = mangle(data, n, true, out);
  if (!out.empty()) inner_->write(out.data(), out.size());
  if (used < n) {
    inner_->close();
    throw TransportClosed(inner_->description() + ": disconnected after " +
                          std::to_string(cfg_.disconnect_after) + " bytes (injected fault)");
  }
}

void FaultTransport::rewrite(const uint8_t* data, size_t n, std::vector<uint8_t>& out) {
  namespace p = hc::proto;
  for (size_t i = 0; i < n; ++i) {
    if (data[i] != 0) {
      frame_.push_back(data[i]);
      continue;
    }
    // A wire frame's body and its closing 0x00: decoded as the host would, a FRAME to damage
    // re-encoded (encode_frame writes both delimiters; the opening one was passed on already).
    p::Decoder d(p::kSideHost);
    d.push(0);
    bool whole = false;
    for (uint8_t b : frame_) whole = d.push(b);
    whole = d.push(0) || whole;
    p::FrameMsg f{};
    uint8_t wire[p::kMaxWireFrame];
    uint16_t len = 0;
    if (whole && d.type() == p::msg::kFrame && p::parse_frame(d.payload(), d.payload_len(), &f) &&
        cfg_.escape_frames.count(f.frame_index) &&
        std::find(escaped_.begin(), escaped_.end(), f.frame_index) == escaped_.end()) {
      f.carrier[0].x_um ^= 1;
      len = p::encode_frame(f, d.seq(), wire, sizeof wire);
    }
    if (len > 1 && len == frame_.size() + 2) {
      out.insert(out.end(), wire + 1, wire + len);
      std::lock_guard<std::mutex> l(mu_);
      escaped_.push_back(f.frame_index);
    } else {
      out.insert(out.end(), frame_.begin(), frame_.end());
      out.push_back(0);
    }
    frame_.clear();
  }
}

size_t FaultTransport::read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) {
  if (max == 0) return 0;
  if (read_pending_.empty()) check_open();
  maybe_stall();
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + timeout;
  while (read_pending_.empty()) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock::now());
    uint8_t tmp[512];
    const size_t got =
        inner_->read(tmp, sizeof tmp, left.count() > 0 ? left : std::chrono::milliseconds(0));
    if (got == 0) {
      if (left.count() <= 0) return 0;
      continue;
    }
    std::vector<uint8_t> out;
    size_t used = 0;
    if (cfg_.escape_frames.empty()) {
      used = mangle(tmp, got, false, out);
    } else {
      std::vector<uint8_t> whole;
      rewrite(tmp, got, whole);
      used = mangle(whole.data(), whole.size(), false, out) == whole.size() ? got : 0;
    }
    read_pending_.insert(read_pending_.end(), out.begin(), out.end());
    if (used < got) {
      inner_->close();
      if (read_pending_.empty())
        throw TransportClosed(inner_->description() + ": disconnected after " +
                              std::to_string(cfg_.disconnect_after) + " bytes (injected fault)");
      break;
    }
    if (clock::now() >= deadline) break;
  }
  size_t n = 0;
  while (n < max && !read_pending_.empty()) {
    buf[n++] = read_pending_.front();
    read_pending_.pop_front();
  }
  return n;
}

void FaultTransport::flush() {
  check_open();
  read_pending_.clear();
  frame_.clear();
  inner_->flush();
}

void FaultTransport::drain() {
  check_open();
  inner_->drain();
}

void FaultTransport::close() {
  inner_->close();
}

bool FaultTransport::is_open() const {
  std::lock_guard<std::mutex> l(mu_);
  return !counts_.disconnected && inner_->is_open();
}

std::string FaultTransport::description() const {
  return "faults(seed " + std::to_string(cfg_.seed) + ") over " + inner_->description();
}

std::vector<FaultEvent> FaultTransport::events() const {
  std::lock_guard<std::mutex> l(mu_);
  return events_;
}

std::vector<uint32_t> FaultTransport::escaped_frames() const {
  std::lock_guard<std::mutex> l(mu_);
  return escaped_;
}

FaultCounts FaultTransport::counts() const {
  std::lock_guard<std::mutex> l(mu_);
  return counts_;
}

std::vector<uint8_t> FaultTransport::replay(const std::vector<uint8_t>& original,
                                            const std::vector<FaultEvent>& events, bool written) {
  std::vector<uint8_t> out;
  out.reserve(original.size());
  size_t e = 0;
  auto next_event = [&]() -> const FaultEvent* {
    while (e < events.size() &&
           (events[e].written != written || events[e].kind == FaultKind::Stall))
      ++e;
    return e < events.size() ? &events[e] : nullptr;
  };
  for (uint64_t i = 0; i < original.size(); ++i) {
    const FaultEvent* ev = next_event();
    if (ev && ev->offset == i) {
      ++e;
      switch (ev->kind) {
        case FaultKind::Drop:
          continue;
        case FaultKind::Flip:
          out.push_back(ev->result);
          continue;
        case FaultKind::Insert:
          out.push_back(ev->result);
          out.push_back(original[i]);
          continue;
        case FaultKind::Duplicate:
          out.push_back(original[i]);
          out.push_back(original[i]);
          continue;
        case FaultKind::Disconnect:
          return out;
        case FaultKind::Stall:
          break;
      }
    }
    out.push_back(original[i]);
  }
  return out;
}

}  // namespace hc::hil
