#include "train/prompt_benchmark.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

namespace anyrig::train {
namespace {

const std::set<std::string>& KnownChecks() {
  static const std::set<std::string> checks = {
      "speed", "hand_side", "foot_side", "turn_side", "turn_back", "sit", "crawl",
      "lie",   "jump",      "kick",      "still",     "gallop_vs_idle", "walk_vs_run"};
  return checks;
}

std::vector<std::string> SplitTabs(const std::string& line) {
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(line);
  while (std::getline(in, part, '\t')) out.push_back(part);
  if (!line.empty() && line.back() == '\t') out.push_back("");
  return out;
}

std::string F(double v, int digits = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

// A side check: the named limb's lift against the other's.
PromptVerdict Side(const PromptCase& c, double left, double right,
                   const std::string& limb) {
  PromptVerdict v;
  if (left < 0 || right < 0) {
    v.measured = "no left/right " + limb + " found on the rig";
    return v;
  }
  const bool want_left = c.expect == "left";
  const double named = want_left ? left : right, other = want_left ? right : left;
  v.passed = named > 0.05 && other * 3 < named;
  v.measured = "left " + limb + " " + F(left) + " h, right " + F(right) + " h";
  return v;
}

}  // namespace

Result<std::vector<PromptCase>> ReadPromptTable(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::vector<PromptCase> out;
  std::set<std::string> ids;
  std::string line;
  bool header = false;
  for (int n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto f = SplitTabs(line);
    const std::string where = path + ":" + std::to_string(n);
    if (!header) {
      if (f.size() != 6 || f[0] != "id" || f[1] != "rig_kind" || f[2] != "prompt" || f[3] != "check") {
        return Status::Error(where + ": expected the header 'id rig_kind prompt check group expect' (tab-separated)");
      }
      header = true;
      continue;
    }
    if (f.size() != 6) {
      return Status::Error(where + ": expected 6 tab-separated fields, found " + std::to_string(f.size()));
    }
    PromptCase c{f[0], f[1], f[2], f[3], f[4], f[5], n};
    if (c.id.empty() || !ids.insert(c.id).second) return Status::Error(where + ": empty or repeated id '" + c.id + "'");
    if (c.rig_kind != "human" && c.rig_kind != "creature") {
      return Status::Error(where + ": rig_kind must be human or creature, got '" + c.rig_kind + "'");
    }
    if (c.prompt.empty()) return Status::Error(where + ": empty prompt");
    if (!KnownChecks().count(c.check)) return Status::Error(where + ": unknown check '" + c.check + "'");
    const bool grouped = c.check == "speed" || c.check == "gallop_vs_idle" || c.check == "walk_vs_run" ||
                         (c.check == "jump" && c.expect != "yes");
    if (grouped && c.group.empty()) return Status::Error(where + ": check '" + c.check + "' needs a group");
    out.push_back(c);
  }
  if (!header) return Status::Error(path + ": no header line");
  if (out.empty()) return Status::Error(path + ": no prompts");
  return out;
}

std::vector<PromptVerdict> ScorePrompts(const std::vector<PromptCase>& cases,
                                        const std::vector<PromptRun>& runs) {
  // runs of one group on one rig with one seed, for the group checks
  std::map<std::string, std::vector<const PromptRun*>> groups;
  const auto group_key = [&](const PromptRun& r) {
    return cases[r.case_index].check + "|" + cases[r.case_index].group + "|" + r.rig + "|" + std::to_string(r.seed);
  };
  for (const PromptRun& r : runs) {
    if (!cases[r.case_index].group.empty()) groups[group_key(r)].push_back(&r);
  }
  std::vector<PromptVerdict> out;
  for (const PromptRun& r : runs) {
    const PromptCase& c = cases[r.case_index];
    const MotionProbe& p = r.probe;
    PromptVerdict v;
    if (c.check == "hand_side") {
      v = Side(c, p.left_hand_lift, p.right_hand_lift, "hand");
    } else if (c.check == "foot_side") {
      v = Side(c, p.left_foot_lift, p.right_foot_lift, "foot");
    } else if (c.check == "turn_side") {
      v.passed = c.expect == "left" ? p.heading_change > 45 : p.heading_change < -45;
      v.measured = "heading " + F(p.heading_change, 0) + " deg (+ left)";
    } else if (c.check == "turn_back") {
      v.passed = std::abs(p.heading_change) > 120;
      v.measured = "heading " + F(p.heading_change, 0) + " deg";
    } else if (c.check == "sit") {
      v.passed = p.root_height_min < 0.75;
      v.measured = "root down to " + F(p.root_height_min) + " of standing";
    } else if (c.check == "crawl") {
      v.passed = p.root_height_median < 0.6 && p.root_speed > 0.1;
      v.measured = "root at " + F(p.root_height_median) + " of standing, " + F(p.root_speed) + " h/s";
    } else if (c.check == "lie") {
      v.passed = p.root_height_end < 0.35;
      v.measured = "root ends at " + F(p.root_height_end) + " of standing";
    } else if (c.check == "kick") {
      const double foot = std::max(p.left_foot_lift, p.right_foot_lift);
      v.passed = foot > 0.25;
      v.measured = foot < 0 ? "no feet found on the rig" : "foot up " + F(foot) + " h";
    } else if (c.check == "still") {
      v.passed = p.root_speed < 0.05 && p.joint_speed < 0.4;
      v.measured = F(p.root_speed) + " h/s, joints " + F(p.joint_speed) + " rad/s";
    } else if (c.check == "jump" && c.expect == "yes") {
      v.passed = p.root_lift > 0.08;
      v.measured = "root lift " + F(p.root_lift) + " h";
    } else {
      // group checks: this run against the others of its group (same rig and seed)
      const auto& members = groups[group_key(r)];
      bool ok = members.size() > 1;
      std::ostringstream m;
      for (const PromptRun* o : members) {
        if (o == &r) continue;
        const PromptCase& oc = cases[o->case_index];
        if (c.check == "speed") {
          const int mine = std::atoi(c.expect.c_str()), theirs = std::atoi(oc.expect.c_str());
          if (mine != theirs) ok = ok && ((mine > theirs) == (p.root_speed > o->probe.root_speed));
        } else if (c.check == "jump") {
          if (c.expect != oc.expect) ok = ok && ((c.expect == "high") == (p.root_lift > o->probe.root_lift));
        } else if (c.check == "gallop_vs_idle" || c.check == "walk_vs_run") {
          if (c.expect == oc.expect) continue;
          const bool joints = c.check == "gallop_vs_idle";
          const double factor = joints ? 3.0 : 1.3;
          const double fast = c.expect == "fast" ? (joints ? p.joint_speed : p.root_speed)
                                                 : (joints ? o->probe.joint_speed : o->probe.root_speed);
          const double slow = c.expect == "fast" ? (joints ? o->probe.joint_speed : o->probe.root_speed)
                                                 : (joints ? p.joint_speed : p.root_speed);
          ok = ok && fast >= factor * slow;
        }
      }
      if (c.check == "speed") m << "root " << F(p.root_speed) << " h/s (rank " << c.expect << ")";
      if (c.check == "jump") m << "root lift " << F(p.root_lift) << " h (" << c.expect << ")";
      if (c.check == "gallop_vs_idle") m << "joints " << F(p.joint_speed) << " rad/s (" << c.expect << ")";
      if (c.check == "walk_vs_run") m << "root " << F(p.root_speed) << " h/s (" << c.expect << ")";
      if (members.size() < 2) m << ", no other member of group " << c.group << " on this rig";
      v.passed = ok;
      v.measured = m.str();
    }
    v.case_index = r.case_index;
    v.rig = r.rig;
    v.seed = r.seed;
    out.push_back(v);
  }
  return out;
}

}  // namespace anyrig::train
