#pragma once
// Shared by the fuzz targets (docs/fuzzing.md): the readers take paths, so each input is written
// to a file of a per-process directory under /dev/shm (or /tmp) with the extension the reader
// needs; and the one rule for every reader and validate(): only a one-line depthavoid::Error
// that names the file may escape. Anything else aborts, which libFuzzer reports as a crash.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <new>
#include <string>

#include <opencv2/core.hpp>

#include "depthavoid/core/error.hpp"

namespace depthavoid_fuzz {

/// Prints "fuzz target: <what>" and aborts (a crash for libFuzzer, with the stack).
[[noreturn]] inline void die(const std::string& what) {
  std::fprintf(stderr, "\n==== fuzz target: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

#define DEPTHAVOID_FUZZ_CHECK(cond, message)                                                   \
  do {                                                                                         \
    if (!(cond)) ::depthavoid_fuzz::die(std::string("check failed: " #cond ": ") + (message)); \
  } while (0)

/// The per-process scratch directory (created on first use, removed at exit). libFuzzer ends
/// with _Exit() after a time limit or a crash, which skips atexit: the directories of processes
/// that are gone are removed here.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    const std::string prefix = "depthavoid-fuzz-";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(base, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind(prefix, 0) != 0) continue;
      const std::string pid = name.substr(prefix.size());
      if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
      if (!fs::exists("/proc/" + pid)) fs::remove_all(e.path(), ec);
    }
    fs::path d = base / (prefix + std::to_string(getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratch_dir(), ec);
    });
    return d;
  }();
  return dir;
}

/// A file of the scratch directory that each input is written to.
class InputFile {
 public:
  explicit InputFile(const std::string& name) : path_((scratch_dir() / name).string()) {}
  const std::string& write(const std::uint8_t* data, std::size_t size) const {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (f == nullptr) die("cannot write " + path_);
    if (size > 0 && std::fwrite(data, 1, size, f) != size) die("cannot write " + path_);
    std::fclose(f);
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// Runs f(). Returns true when it returned, false when it threw a depthavoid::Error whose
/// message is one printable line of at most 600 characters that starts with "depthavoid: " and
/// (when `path` is not empty) names the file. Aborts on any other exception or message.
template <typename F>
bool only_error_escapes(const char* reader, const std::string& path, F&& f) {
  try {
    f();
    return true;
  } catch (const depthavoid::Error& e) {
    const std::string m = e.what();
    if (m.rfind("depthavoid: ", 0) != 0) die(std::string(reader) + ": Error without the prefix: " + m);
    for (const char c : m) {
      const auto u = static_cast<unsigned char>(c);
      if (u < 0x20 || u == 0x7f)
        die(std::string(reader) + ": Error message with a control character (" + std::to_string(u) + "): " + m);
    }
    if (m.size() > 600)
      die(std::string(reader) + ": Error message of " + std::to_string(m.size()) + " characters: " + m);
    if (!path.empty() && m.find(path) == std::string::npos) {
      die(std::string(reader) + ": Error message does not name the file: " + m);
    }
    return false;
  } catch (const std::bad_alloc&) {
    die(std::string(reader) + ": std::bad_alloc escaped");
  } catch (const cv::Exception& e) {
    die(std::string(reader) + ": cv::Exception escaped: " + e.what());
  } catch (const std::exception& e) {
    die(std::string(reader) + ": an exception other than depthavoid::Error escaped: " + e.what());
  } catch (...) {
    die(std::string(reader) + ": an exception that is not a std::exception escaped");
  }
}

/// OpenCV without worker threads (the targets are single-threaded; no pool to leak or race).
inline int init_opencv() {
  cv::setNumThreads(0);
  return 0;
}

}  // namespace depthavoid_fuzz
