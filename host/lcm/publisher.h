// amb::lcm::Publisher: the one place that publishes the bench's signals and counters on LCM.
//
// Like Drake's systems/lcm, LCM lives here only: this header includes no LCM header, the bench
// hands over the plain structs of host/lcm/signals.h, and publisher.cpp converts them to the
// lcm-gen types amb.signals_t / amb.counters_t (host/lcm/types/*.lcm) on channels AMB_SIGNALS and
// AMB_COUNTERS.
//
// Use (what `hil_bench --lcm [URL] --lcm-log FILE --lcm-rate HZ` maps to):
//
//   amb::lcm::Publisher publisher(url, 1000.0);   // 1 kHz of simulated time; throws LcmError
//   ...each controller sample: publisher.publish(signal_sample);   // decimated to 1 kHz
//                              publisher.publish(counter_sample);  // decimated to counters_rate_hz
//   ...end of run: publisher.publish_now(final_counters); publisher.close();  // or let it go out of scope
//
// URLs: `memq://` (in-process, tests), `file://FILE?mode=w` (writes an LCM log directly, readable
// by lcm-logplayer and Python's lcm.EventLog; Publisher::log_url(FILE) builds it), `udpm://...`
// (UDP multicast, for lcm-spy; never on this machine outside a private network namespace).
// Publisher::default_url() is $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0: the caller asks
// for it explicitly; an empty URL is an error here, so nothing publishes multicast by accident.
//
// Decimation: the period is 1/rate_hz seconds of *simulated* time (clock / 100 MHz), not of wall
// time, so a run publishes the same messages however fast it runs (determinism: same seed, same
// bits in the payloads; the log's own event timestamps are wall time, set by LCM). A sample is
// published when it is the first one whose clock falls into a new period,
// floor(clock * rate_hz / 100 MHz); the first sample is always published; a clock that goes back
// (the bench was reset) starts the decimation over.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "lcm/signals.h"

// Declared only, for the constructor that shares an LCM instance; no LCM header comes in here.
namespace lcm {
class LCM;
}

namespace amb::lcm {

// Every failure of the publisher: one line naming the URL (or the value) and the fix.
class LcmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Decides which calls a publisher passes on: the first call in each period of 1/rate_hz seconds of
// simulated time. No LCM inside; Publisher uses one per channel.
class Decimator {
 public:
  // rate_hz: > 0 and at most the 100 MHz clock; otherwise LcmError.
  explicit Decimator(double rate_hz);
  // True when `clock` opens a new period (and remembers it), false otherwise.
  bool due(int64_t clock);
  // Forget the last period: the next call is due.
  void reset() { have_last_ = false; }
  double rate_hz() const { return rate_hz_; }

 private:
  double rate_hz_;
  bool have_last_ = false;
  int64_t last_clock_ = 0, last_period_ = 0;
};

class Publisher {
 public:
  // Opens `url`; rate_hz = AMB_SIGNALS rate, counters_rate_hz = AMB_COUNTERS rate (0: same as
  // rate_hz), both in Hz of simulated time. Throws LcmError when the URL cannot be opened
  // (malformed, unknown provider, file:// in a missing folder or not in write mode, udpm with no
  // multicast route, ...) or a rate is not a positive number.
  Publisher(const std::string& url, double rate_hz, double counters_rate_hz = 0.0);
  // Publishes through an LCM instance the caller owns too, e.g. a `memq://` one that a subscriber
  // in the same process also uses (memq delivers only within one instance: tests/host_lcm).
  // url() then reads "(shared LCM instance)". Throws LcmError when `instance` is null or not good.
  Publisher(std::shared_ptr<::lcm::LCM> instance, double rate_hz, double counters_rate_hz = 0.0);
  ~Publisher();  // close(): a file:// log is complete on disk afterwards
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;
  Publisher(Publisher&&) noexcept;
  Publisher& operator=(Publisher&&) noexcept;

  // Decimated publishing: true when this call published. Throws LcmError if LCM refuses the
  // message (e.g. the log's disk is full) or the publisher is closed.
  bool publish(const SignalSample& sample);
  bool publish(const CounterSample& sample);
  // Publish regardless of the rate (e.g. the final counters of a run); does not move the decimator.
  void publish_now(const SignalSample& sample);
  void publish_now(const CounterSample& sample);

  // Also write every message published from now on as a CSV row (host/lcm/sample_csv.h columns,
  // written from the plain structs, not from the LCM messages, so comparing a log with its CSV
  // checks the conversion). Empty path: that channel is not mirrored. Throws LcmError when a file
  // cannot be created.
  void mirror_to_csv(const std::string& signals_csv, const std::string& counters_csv);

  // Closes the LCM instance (a file:// log is flushed and closed; a shared instance is only let go)
  // and the CSV mirrors. Idempotent.
  void close();
  bool is_open() const;

  const std::string& url() const;
  double rate_hz() const;
  double counters_rate_hz() const;
  uint64_t signals_published() const;
  uint64_t counters_published() const;
  // Bytes of the events published so far as an LCM log (file://) holds them: what the log's size
  // must be once it is closed (a shorter log lost a write the LCM library did not report).
  uint64_t event_bytes() const;

  // $LCM_DEFAULT_URL when set and not empty, else kDefaultUrl (UDP multicast: see above).
  static std::string default_url();
  // The URL that writes an LCM log to `path` ("file://PATH?mode=w"): what --lcm-log FILE maps to.
  static std::string log_url(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace amb::lcm
