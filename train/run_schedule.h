// Wall-clock schedule shared by the training loops: a checkpoint every checkpoint_minutes and
// a stop when --max-minutes is used up (a stop writes the final checkpoint and model instead).
#pragma once

#include <chrono>

namespace anyrig::train {

class RunSchedule {
 public:
  enum class Action { kContinue, kCheckpoint, kStop };

  RunSchedule(double checkpoint_minutes, double max_minutes)
      : checkpoint_seconds_(checkpoint_minutes * 60.0), max_minutes_(max_minutes),
        start_(Clock::now()), last_checkpoint_(start_) {}

  // After each step; `last_step` is true after the final one (no checkpoint then: the caller
  // saves the model anyway). kCheckpoint restarts the checkpoint clock.
  Action AfterStep(bool last_step) {
    const auto now = Clock::now();
    const double minutes = std::chrono::duration<double>(now - start_).count() / 60.0;
    if (max_minutes_ > 0 && minutes >= max_minutes_) return Action::kStop;
    if (!last_step && std::chrono::duration<double>(now - last_checkpoint_).count() >=
                          checkpoint_seconds_) {
      last_checkpoint_ = now;
      return Action::kCheckpoint;
    }
    return Action::kContinue;
  }

 private:
  using Clock = std::chrono::steady_clock;
  double checkpoint_seconds_, max_minutes_;
  Clock::time_point start_, last_checkpoint_;
};

}  // namespace anyrig::train
