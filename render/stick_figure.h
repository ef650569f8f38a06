// What the renderer and the viewer draw of a motion: world positions of joints and End Sites
// per frame (Y up), the bones between them, the side of each bone, the floor height and the
// direction the character faces. Built once per clip from Skeleton + Motion.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig::render {

enum class Side { kCenter, kLeft, kRight };

// Side from a joint name: a word "left"/"l" or "right"/"r" after splitting on non-letters and
// camelCase ("LeftUpLeg", "FrontLeg_L", "l_hip", "Arm.R"); kCenter when neither.
Side SideFromName(const std::string& name);

// kAuto: the up axis skeleton/canonical.h finds (legs pointing down, else +Y).
enum class UpAxis { kAuto, kY, kZ };

struct StickFigure {
  double fps = 30.0;
  int num_frames = 0;
  int num_points = 0;                      // P = joints + End Sites
  std::vector<Eigen::Vector3d> points;     // [T*P], Y up
  std::vector<std::pair<int, int>> bones;  // point indices (parent, child), non-degenerate
  std::vector<Side> bone_sides;            // [bones]
  std::vector<bool> drawn;                 // [P] points shown as joint dots
  int root_point = 0;                      // the motion root: its floor trace is the trail
  double ground = 0.0;                     // floor height (y)
  double size = 1.0;                       // typical extent of the figure (bounding box diagonal)
  Eigen::Vector2d facing{0.0, 1.0};        // (x, z) unit direction the character faces

  const Eigen::Vector3d& point(int t, int p) const {
    return points[static_cast<size_t>(t) * num_points + p];
  }
  // Positions at a fractional frame (linear between neighbours, clamped to the clip): [P].
  std::vector<Eigen::Vector3d> PointsAt(double frame) const;
};

// `first_frame`, `end_frame`: source frames [first, end) to keep (end -1: to the last). A rig
// with no motion becomes one frame of its rest pose. Errors name the range.
Result<StickFigure> BuildStickFigure(const Skeleton& skeleton, const Motion& motion, UpAxis up,
                                     int first_frame = 0, int end_frame = -1);

}  // namespace anyrig::render
