// Video files (.mp4 H.264, .gif) through the ffmpeg program: raw RGB frames go down a pipe.
// The video is written to a temporary file and renamed when ffmpeg has finished cleanly, so a
// missing ffmpeg, a failed encode or an abandoned encoder leaves no partial file.
#pragma once

#include <memory>
#include <string>

#include "render/image.h"
#include "skeleton/status.h"

namespace anyrig::render {

enum class VideoFormat { kMp4, kGif };

// From the path's extension (.mp4 or .gif, any case); error for anything else.
Result<VideoFormat> VideoFormatForPath(const std::string& path);

// The ffmpeg program used: $ANYRIG_FFMPEG when set, else "ffmpeg" on PATH.
std::string FfmpegProgram();

class VideoEncoder {
 public:
  // Starts ffmpeg. width and height must be even for mp4 (H.264 with yuv420p).
  static Result<std::unique_ptr<VideoEncoder>> Open(const std::string& path, int width, int height,
                                                    double fps);
  ~VideoEncoder();  // stops ffmpeg and removes the temporary file unless Finish() succeeded
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  // The image must have the size given to Open.
  Status AddFrame(const Image& frame);
  // Closes the pipe, waits for ffmpeg and renames the file into place.
  Status Finish();

 private:
  VideoEncoder() = default;
  Status FailWithLog(const std::string& what);

  std::string path_, temporary_, log_path_;
  int width_ = 0, height_ = 0;
  int pipe_fd_ = -1;
  int pid_ = -1;
  bool finished_ = false;
};

}  // namespace anyrig::render
