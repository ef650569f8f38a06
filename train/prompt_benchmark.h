// The plain-language benchmark (bench/plain_language/): prompts written the way people type,
// each with a kinematic check, scored on generated motion (MotionProbe of
// train/generator_probes.h). A table of cases, then verdicts per (case, rig, seed):
//   speed           root ground speed rises with `expect` (rank) within a group
//   hand_side       the named hand lifts more than 3x the other and more than 0.05 heights
//   foot_side       the same for the feet
//   turn_side       the heading turns more than 45 degrees toward the named side
//   turn_back       the heading turns more than 120 degrees
//   sit             the root drops below 0.75 of its standing height
//   crawl           the root's median height stays below 0.6 of standing, travelling > 0.1 h/s
//   lie             the root ends below 0.35 of its standing height
//   jump            `yes`: the root lifts more than 0.08 heights; `high`/`low`: the high one of
//                   a group lifts more
//   kick            a foot rises more than 0.25 heights
//   still           root speed under 0.05 h/s and joint speed under 0.4 rad/s
//   gallop_vs_idle  `fast` moves its joints at least 3x as fast as `slow` in its group
//   walk_vs_run     `fast` travels at least 1.3x as fast as `slow` in its group
#pragma once

#include <map>
#include <string>
#include <vector>

#include "skeleton/status.h"
#include "train/generator_probes.h"

namespace anyrig::train {

struct PromptCase {
  std::string id, rig_kind, prompt, check, group, expect;  // rig_kind: human | creature
  int line = 0;
};

// Reads a tab-separated table with the header `id rig_kind prompt check group expect`; errors
// name the file and line (an unknown check, a missing field, a repeated id).
Result<std::vector<PromptCase>> ReadPromptTable(const std::string& path);

// A generated clip of a case on a rig with a seed, measured.
struct PromptRun {
  int case_index = -1;
  std::string rig;
  int seed = 0;
  MotionProbe probe;
};

struct PromptVerdict {
  int case_index = -1;
  std::string rig;
  int seed = 0;
  bool passed = false;
  std::string measured;  // what decided it, e.g. "left hand 0.31 h, right 0.04 h"
};

// One verdict per run; group checks compare runs of one rig and seed.
std::vector<PromptVerdict> ScorePrompts(const std::vector<PromptCase>& cases,
                                        const std::vector<PromptRun>& runs);

}  // namespace anyrig::train
