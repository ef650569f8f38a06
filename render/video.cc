#include "render/video.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "render/output_file.h"

namespace anyrig::render {
namespace {

std::string LowerExtension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::string Tail(const std::string& path, size_t max_chars) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s.size() > max_chars ? "..." + s.substr(s.size() - max_chars) : s;
}

}  // namespace

Result<VideoFormat> VideoFormatForPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  if (ext == "mp4") return VideoFormat::kMp4;
  if (ext == "gif") return VideoFormat::kGif;
  return Status::Error(path + ": unknown video format '." + ext + "' (use .mp4 or .gif)");
}

std::string FfmpegProgram() {
  const char* env = std::getenv("ANYRIG_FFMPEG");
  return env && *env ? env : "ffmpeg";
}

Result<std::unique_ptr<VideoEncoder>> VideoEncoder::Open(const std::string& path, int width,
                                                         int height, double fps) {
  auto format = VideoFormatForPath(path);
  if (!format.ok()) return format.status();
  if (width <= 0 || height <= 0 || !(fps > 0.0)) {
    return Status::Error(path + ": bad video size or fps");
  }
  if (*format == VideoFormat::kMp4 && (width % 2 || height % 2)) {
    return Status::Error(path + ": mp4 needs an even width and height, got " +
                         std::to_string(width) + "x" + std::to_string(height));
  }
  std::unique_ptr<VideoEncoder> encoder(new VideoEncoder());
  encoder->path_ = path;
  encoder->temporary_ = TemporaryPathFor(path);
  encoder->log_path_ = encoder->temporary_ + ".log";
  encoder->width_ = width;
  encoder->height_ = height;

  char rate[32];
  std::snprintf(rate, sizeof(rate), "%.6g", fps);
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  std::vector<std::string> args = {
      FfmpegProgram(), "-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
      "-pix_fmt",      "rgb24",    "-s",           size,        "-r",    rate, "-i", "pipe:0"};
  if (*format == VideoFormat::kMp4) {
    args.insert(args.end(), {"-c:v", "libx264", "-preset", "veryfast", "-crf", "20", "-pix_fmt",
                             "yuv420p", "-movflags", "+faststart", "-f", "mp4"});
  } else {
    // One palette for the whole clip (renders have few colours), no dithering noise.
    args.insert(args.end(),
                {"-filter_complex",
                 "split[a][b];[a]palettegen=max_colors=64[p];[b][p]paletteuse=dither=none", "-loop",
                 "0", "-f", "gif"});
  }
  args.push_back(encoder->temporary_);

  int data_pipe[2], exec_pipe[2];
  if (pipe(data_pipe) != 0) return Status::Error(path + ": pipe failed");
  if (pipe2(exec_pipe, O_CLOEXEC) != 0) {
    close(data_pipe[0]);
    close(data_pipe[1]);
    return Status::Error(path + ": pipe failed");
  }
  const int log_fd = ::open(encoder->log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(data_pipe[0], 0);
    if (log_fd >= 0) {
      dup2(log_fd, 1);
      dup2(log_fd, 2);
    }
    close(data_pipe[0]);
    close(data_pipe[1]);
    close(exec_pipe[0]);
    execvp(argv[0], argv.data());
    const int err = errno;
    (void)!write(exec_pipe[1], &err, sizeof(err));
    _exit(127);
  }
  close(data_pipe[0]);
  close(exec_pipe[1]);
  if (log_fd >= 0) close(log_fd);
  if (pid < 0) {
    close(data_pipe[1]);
    close(exec_pipe[0]);
    return Status::Error(path + ": fork failed");
  }
  int exec_errno = 0;
  const ssize_t got = read(exec_pipe[0], &exec_errno, sizeof(exec_errno));
  close(exec_pipe[0]);
  encoder->pid_ = pid;
  encoder->pipe_fd_ = data_pipe[1];
  if (got == static_cast<ssize_t>(sizeof(exec_errno))) {
    waitpid(pid, nullptr, 0);
    encoder->pid_ = -1;
    close(encoder->pipe_fd_);
    encoder->pipe_fd_ = -1;
    std::remove(encoder->log_path_.c_str());
    return Status::Error(path + ": cannot run '" + args[0] + "' (" + std::strerror(exec_errno) +
                         "); install ffmpeg (apt-get install ffmpeg) or set ANYRIG_FFMPEG");
  }
  return encoder;
}

VideoEncoder::~VideoEncoder() {
  if (pipe_fd_ >= 0) close(pipe_fd_);
  if (pid_ > 0) {
    if (!finished_) kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
  }
  if (!finished_) std::remove(temporary_.c_str());
  std::remove(log_path_.c_str());
}

Status VideoEncoder::FailWithLog(const std::string& what) {
  if (pipe_fd_ >= 0) close(pipe_fd_);
  pipe_fd_ = -1;
  int status = 0;
  if (pid_ > 0) waitpid(pid_, &status, 0);
  pid_ = -1;
  std::remove(temporary_.c_str());
  const std::string log = Tail(log_path_, 600);
  return Status::Error(path_ + ": " + what + (log.empty() ? "" : ": ffmpeg said: " + log));
}

Status VideoEncoder::AddFrame(const Image& frame) {
  if (frame.width != width_ || frame.height != height_) {
    return Status::Error(path_ + ": frame of " + std::to_string(frame.width) + "x" +
                         std::to_string(frame.height) + ", video is " + std::to_string(width_) +
                         "x" + std::to_string(height_));
  }
  if (pipe_fd_ < 0) return Status::Error(path_ + ": encoder is closed");
  // A dead ffmpeg must give an error here, not kill the program with SIGPIPE.
  struct sigaction ignore = {}, previous = {};
  ignore.sa_handler = SIG_IGN;
  sigaction(SIGPIPE, &ignore, &previous);
  const std::uint8_t* data = frame.pixels.data();
  size_t left = frame.pixels.size();
  bool broken = false;
  while (left > 0) {
    const ssize_t n = write(pipe_fd_, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      broken = true;
      break;
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  sigaction(SIGPIPE, &previous, nullptr);
  if (broken) return FailWithLog("ffmpeg stopped reading frames");
  return Status::Ok();
}

Status VideoEncoder::Finish() {
  if (pipe_fd_ < 0) return Status::Error(path_ + ": encoder is closed");
  close(pipe_fd_);
  pipe_fd_ = -1;
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::remove(temporary_.c_str());
    const std::string log = Tail(log_path_, 600);
    return Status::Error(path_ + ": ffmpeg failed" + (log.empty() ? "" : ": " + log));
  }
  Status committed = CommitTemporary(temporary_, path_);
  finished_ = committed.ok();
  return committed;
}

}  // namespace anyrig::render
