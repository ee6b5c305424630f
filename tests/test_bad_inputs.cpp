// The readers' regression corpus (tests/data/bad-inputs/, see its README.md): every file gives a
// one-line depthavoid::Error from its reader — in-process, within 5 s (a watchdog), and under a
// 1 GiB address-space limit — and through the command a non-zero exit, one line on stderr that
// names the file, and no output in --out. calib_ok.txt, the control, loads. Also the limits
// around them: the KITTI round trip, the ring's and the geometry's ranges, the picture of tiny
// images and of geometries whose depths are all infinite (docs/formats.md, "Limits and what the
// readers reject").

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <new>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "depthavoid/core/depth_image.hpp"
#include "depthavoid/core/error.hpp"
#include "depthavoid/core/obstacle_avoider.hpp"
#include "depthavoid/core/selectors/ring.hpp"
#include "depthavoid/core/stereo_geometry.hpp"
#include "depthavoid/io/calibration.hpp"
#include "depthavoid/io/config_io.hpp"
#include "depthavoid/io/depth_io.hpp"
#include "depthavoid/io/sequences.hpp"
#include "depthavoid/io/yaml.hpp"
#include "depthavoid/stereo/calibration.hpp"
#include "depthavoid/stereo/file_config.hpp"
#include "depthavoid/viz/visualize.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using depthavoid::DepthImage;
using depthavoid::Error;
using depthavoid::StereoGeometry;
using depthavoid::test::TempDir;

const fs::path kCorpus = fs::path(DEPTHAVOID_SOURCE_DIR) / "tests" / "data" / "bad-inputs";
constexpr const char* kControl = "calib_ok.txt";
constexpr int kWatchdogSeconds = 5;
// The address space a child may use for a reader: 1 GiB, or no limit under AddressSanitizer, which
// reserves terabytes of address space (RLIMIT_AS cannot apply there).
#ifdef DEPTHAVOID_TEST_ASAN
constexpr rlim_t kAddressSpaceLimit = 0;
#else
constexpr rlim_t kAddressSpaceLimit = rlim_t{1} << 30;
#endif

// OpenCV's worker threads are not started in this process, so that a forked child never waits
// for threads it does not have.
const bool kSingleThreaded = [] {
  cv::setNumThreads(0);
  return true;
}();

std::vector<std::string> corpus() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(kCorpus)) {
    if (e.is_regular_file() && e.path().filename() != "README.md") names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

enum class Reader { kDepthFile, kOpenCvCalibration, kGeometryYaml, kConfig, kCalibration, kUnknown };

// The corpus README's table: the name says which reader takes the file.
Reader reader_of(const std::string& name) {
  if (starts_with(name, "pfm-") || starts_with(name, "dimg-") || starts_with(name, "kitti_png-"))
    return Reader::kDepthFile;
  if (starts_with(name, "opencv_calib-") || (starts_with(name, "stereo_") && ends_with(name, ".yml")) ||
      (starts_with(name, "yaml_") && ends_with(name, ".yml"))) {
    return Reader::kOpenCvCalibration;
  }
  if (starts_with(name, "geometry_yaml-")) return Reader::kGeometryYaml;
  if (starts_with(name, "config-") || (starts_with(name, "config_") && ends_with(name, ".yaml")))
    return Reader::kConfig;
  if (starts_with(name, "calib_") && ends_with(name, ".txt")) return Reader::kCalibration;
  // yaml_parser_hang_9_bytes.yaml: a config by its extension (the README's yaml_*.yml are
  // calibrations); it goes to both YAML readers below.
  if (starts_with(name, "yaml_") && ends_with(name, ".yaml")) return Reader::kConfig;
  return Reader::kUnknown;
}

// What a reader did with a file.
struct Outcome {
  enum Kind : char { kLoaded = 'L', kError = 'E', kOther = 'O', kNothing = '-' } kind = kNothing;
  std::string message;
};

// The file through its reader, in this process; for a config that loads, the avoider is built
// from it too (a config must not make it allocate without bound).
Outcome read_with_its_reader(const fs::path& file) {
  const std::string path = file.string(), name = file.filename().string();
  try {
    switch (reader_of(name)) {
      case Reader::kDepthFile: (void)depthavoid::load_depth_image(path); break;
      case Reader::kOpenCvCalibration: (void)depthavoid::read_opencv_stereo_calibration(path); break;
      case Reader::kGeometryYaml: (void)depthavoid::read_geometry_yaml(path); break;
      case Reader::kCalibration: (void)depthavoid::load_calibration(path); break;
      case Reader::kConfig: {
        depthavoid::FileConfig config;
        depthavoid::read_config(path, config);
        const depthavoid::ObstacleAvoider avoider(StereoGeometry::from_fov(640, 480, 1.1, 0.3), config.avoider);
        break;
      }
      case Reader::kUnknown: return {Outcome::kOther, "no reader for the name '" + name + "'"};
    }
  } catch (const Error& e) {
    return {Outcome::kError, e.what()};
  } catch (const std::bad_alloc&) {
    return {Outcome::kOther, "std::bad_alloc"};
  } catch (const std::exception& e) {
    return {Outcome::kOther, std::string("not a depthavoid::Error: ") + e.what()};
  } catch (...) {
    return {Outcome::kOther, "an exception that is not a std::exception"};
  }
  return {Outcome::kLoaded, ""};
}

// How a child ended.
struct ChildRun {
  Outcome outcome;
  bool exited = false;  // _exit(0) after reporting
  int signal = 0;       // the signal that ended it, if any (SIGALRM: the watchdog)
  bool killed_by_parent = false;
  double seconds = 0;
  std::string describe() const {
    std::ostringstream s;
    s << "outcome '" << static_cast<char>(outcome.kind) << "' " << outcome.message << "; ";
    if (signal != 0) s << "ended by signal " << signal << (signal == SIGALRM ? " (watchdog: over 5 s)" : "") << "; ";
    if (killed_by_parent) s << "killed after 20 s; ";
    s << seconds << " s";
    return s.str();
  }
};

// Runs `f` in a forked child under alarm(kWatchdogSeconds) and, when `address_space` > 0, with
// RLIMIT_AS at that many bytes; the child sends its Outcome through a pipe.
ChildRun run_in_child(const std::function<Outcome()>& f, rlim_t address_space = 0) {
  (void)kSingleThreaded;
  ChildRun run;
  int fds[2];
  if (pipe(fds) != 0) {
    run.outcome = {Outcome::kOther, "pipe() failed"};
    return run;
  }
  std::fflush(nullptr);
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    run.outcome = {Outcome::kOther, "fork() failed"};
    return run;
  }
  if (pid == 0) {
    close(fds[0]);
    alarm(kWatchdogSeconds);
    if (address_space > 0) {
      const rlimit limit{address_space, address_space};
      setrlimit(RLIMIT_AS, &limit);
    }
    const Outcome o = f();
    const std::string message = std::string(1, static_cast<char>(o.kind)) + o.message;
    size_t written = 0;
    while (written < message.size()) {
      const ssize_t w = write(fds[1], message.data() + written, message.size() - written);
      if (w <= 0) break;
      written += static_cast<size_t>(w);
    }
    close(fds[1]);
    _exit(0);
  }
  close(fds[1]);
  std::string received;
  char buffer[4096];
  while (true) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > 4.0 * kWatchdogSeconds) {
      kill(pid, SIGKILL);
      run.killed_by_parent = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    const ssize_t got = read(fds[0], buffer, sizeof buffer);
    if (got <= 0) break;
    received.append(buffer, static_cast<size_t>(got));
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.exited = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (WIFSIGNALED(status)) run.signal = WTERMSIG(status);
  if (!received.empty()) {
    run.outcome.kind = static_cast<Outcome::Kind>(received[0]);
    run.outcome.message = received.substr(1);
  }
  return run;
}

// Runs `reader` in a child (run_in_child, with `address_space`) and expects it to throw Error with
// a message that names `path` and holds every fragment.
void expect_child_error(const std::string& path, const std::vector<std::string>& fragments, rlim_t address_space,
                        const std::function<void()>& reader) {
  const ChildRun run = run_in_child(
      [&] {
        try {
          reader();
        } catch (const Error& e) {
          return Outcome{Outcome::kError, e.what()};
        } catch (const std::exception& e) {
          return Outcome{Outcome::kOther, e.what()};
        }
        return Outcome{Outcome::kLoaded, ""};
      },
      address_space);
  ASSERT_TRUE(run.exited) << run.describe();
  ASSERT_EQ(run.outcome.kind, Outcome::kError) << run.describe();
  EXPECT_NE(run.outcome.message.find(path), std::string::npos) << run.outcome.message;
  for (const std::string& f : fragments)
    EXPECT_NE(run.outcome.message.find(f), std::string::npos) << run.outcome.message;
}

// What the message of each file must name besides the file: the field (or the problem) and
// the value. The report of the change lists the messages themselves.
const std::map<std::string, std::vector<std::string>> kExpected = {
    {"calib_f1.txt", {"not a map"}},
    {"calib_del_in_cam0.txt", {"cam0", "\\x7F", "not a 3x3 matrix"}},
    {"calib_f2.txt", {"'M1'", "not a matrix"}},
    {"calib_huge_baseline.txt", {"baseline", "1e+297"}},
    {"calib_negative_doffs.txt", {"doffs", "-1000"}},
    {"config-1.yaml", {"line 17", "control character 0x00"}},
    {"config-2.yaml", {"line 1", "%YAMcL"}},
    {"config-3.yaml", {"step2_radius_px", "4096", "spacing"}},
    {"config_acceleration_subnormal.yaml", {"max_acceleration_mps2", "4.94066e-324", "out of range [0.01"}},
    {"config_minus_inf.yaml", {"line 3", "stages.tracker.max_forward_backward_error_px", "-.inf", "a finite number"}},
    {"config_duplicate_key.yaml", {"decision_distance_m", "twice", "line 2"}},
    {"config_int_wraps.yaml", {"speck.min_segment_size", "4294967396", "wrap"}},
    {"config_tab_in_unknown_key.yaml", {"unknown key", "decision_ds\\x09"}},
    {"config_radius_1e300.yaml", {"corridor.radius_m", "1e+300"}},
    {"config_ring_4096_spacing_1.yaml", {"step2_radius_px", "4096", "spacing"}},
    {"dimg-1.dimg", {"32768", "16384"}},
    {"dimg-2.dimg", {"malformed .dimg header", "\\x03"}},
    {"geometry_yaml-1.yml", {"'width'", "1e+10"}},
    {"geometry_yaml-2.yml", {"line 17", "control character 0x00"}},
    {"geometry_yaml-f1.yml", {"not a map"}},
    {"geometry_yaml-f2.yml", {"'width'", "6e+14"}},
    {"geometry_yaml-f3.yml", {"'baseline_m'", "twice"}},
    {"geometry_yaml-f4.yml", {"line 2"}},
    {"kitti_png-1.png", {"width", "32768", "16384"}},
    {"kitti_png-2.png", {"65535", "4096"}},
    {"kitti_png-palette_1bit_decodes_1GiB.png",
     {"16384x16384", "colour type 3", "decodes to 1073741824 bytes", "512 MiB"}},
    {"opencv_calib-1.yml", {"'image_width'", "1e+12"}},
    {"opencv_calib-2.yml", {"'image_width'", "32768", "16384"}},
    {"opencv_calib-f1.yml", {"not a map"}},
    {"opencv_calib-f10.yml", {"line 2", "indentation"}},
    {"opencv_calib-f11.yml", {"line 2"}},
    {"opencv_calib-f12.yml", {"'M1'", "cols", "co 1"}},
    {"opencv_calib-f2.yml", {"line 2", "indentation"}},
    {"opencv_calib-f3.yml", {"line 2", "indentation"}},
    {"opencv_calib-f4.yml", {"'M1'", "not a matrix"}},
    {"opencv_calib-f5.yml", {"'M1'", "not a matrix"}},
    {"opencv_calib-f6.yml", {"'M1'", "not a matrix"}},
    {"opencv_calib-f7.yml", {"line 1", "%YAM 64"}},
    {"opencv_calib-f8.yml", {"line 2", "indentation"}},
    {"opencv_calib-f9.yml", {"line 2"}},
    {"opencv_calib-xml-nul.yml", {"line 1", "control character 0x00", "XML"}},
    {"opencv_calib-xml-truncated.yml", {"ends inside the tag", "line 1"}},
    {"opencv_calib-xml_20000_keys.yml", {"malformed", "line 3", "more than 16384 XML elements"}},
    {"opencv_calib-xml_nesting_22000.yml", {"malformed", "line 3", "nested deeper than 32 levels"}},
    {"opencv_calib-xml_seq_80000.yml", {"no matrix 'M1'"}},
    {"pfm-1.pfm", {"width", "32768", "16384"}},
    {"pfm-2.pfm", {"width", "22220", "16384"}},
    {"pfm-3.pfm", {"scale", "\\x1C"}},
    {"stereo_D_3_coefficients.yml", {"'D1'", "3 coefficients"}},
    {"stereo_image_width_1e12.yml", {"'image_width'", "1e+12"}},
    {"stereo_matrix_48GiB.yml", {"line 17", "'%'"}},
    {"yaml_length_error.yml", {"line 17", "control character 0x00"}},
    {"yaml_parser_hang.yml", {"line 1", "%YAMcL"}},
    {"yaml_parser_hang_9_bytes.yaml", {"line 2"}},
};

TEST(BadInputs, TheCorpusIsComplete) {
  const std::vector<std::string> names = corpus();
  EXPECT_GE(names.size(), 48u);
  EXPECT_NE(std::find(names.begin(), names.end(), kControl), names.end());
  for (const std::string& name : names) {
    EXPECT_NE(reader_of(name), Reader::kUnknown) << name << ": no reader for this name";
    if (name != kControl) {
      EXPECT_EQ(kExpected.count(name), 1u) << name << ": no expectation";
    }
  }
}

// In-process, each under the watchdog: one line, depthavoid::Error, naming the file, the field and
// the value; the control loads.
TEST(BadInputs, EachGivesAOneLineErrorFromItsReader) {
  for (const std::string& name : corpus()) {
    SCOPED_TRACE(name);
    const fs::path file = kCorpus / name;
    const ChildRun run = run_in_child([&] { return read_with_its_reader(file); });
    ASSERT_TRUE(run.exited) << run.describe();
    EXPECT_LT(run.seconds, kWatchdogSeconds) << run.describe();
    if (name == kControl) {
      EXPECT_EQ(run.outcome.kind, Outcome::kLoaded) << run.describe();
      continue;
    }
    ASSERT_EQ(run.outcome.kind, Outcome::kError) << run.describe();
    const std::string& m = run.outcome.message;
    EXPECT_TRUE(starts_with(m, "depthavoid: ")) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << "more than one line: " << m;
    // Text of the file is quoted with its control bytes escaped (fuzz/regressions: a tab, 0x03,
    // 0x1C and DEL once came through as they were).
    EXPECT_TRUE(std::none_of(
        m.begin(), m.end(),
        [](char c) { return static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) == 0x7f; }))
        << "a control character in: " << m;
    EXPECT_LE(m.size(), 600u) << m;
    EXPECT_NE(m.find(file.string()), std::string::npos) << "the message does not name the file: " << m;
    const auto expected = kExpected.find(name);
    if (expected == kExpected.end()) continue;
    for (const std::string& fragment : expected->second) {
      EXPECT_NE(m.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << m;
    }
  }
}

// The YAML files go through every YAML reader too (a fuzzer does not know which one a user picks).
TEST(BadInputs, EveryYamlFileGivesAnErrorFromEveryYamlReader) {
  for (const std::string& name : corpus()) {
    if (!(ends_with(name, ".yml") || ends_with(name, ".yaml") || ends_with(name, ".txt"))) continue;
    SCOPED_TRACE(name);
    const std::string path = (kCorpus / name).string();
    const std::vector<std::pair<const char*, std::function<void()>>> readers = {
        {"read_config",
         [&] {
           depthavoid::FileConfig c;
           depthavoid::read_config(path, c);
         }},
        {"read_config (AvoiderConfig)",
         [&] {
           depthavoid::AvoiderConfig c;
           depthavoid::read_config(path, c);
         }},
        {"read_geometry_yaml", [&] { (void)depthavoid::read_geometry_yaml(path); }},
        {"read_opencv_stereo_calibration", [&] { (void)depthavoid::read_opencv_stereo_calibration(path); }},
        {"load_calibration", [&] { (void)depthavoid::load_calibration(path); }},
    };
    for (const auto& [reader, call] : readers) {
      SCOPED_TRACE(reader);
      const ChildRun run = run_in_child([&] {
        try {
          call();
        } catch (const Error& e) {
          return Outcome{Outcome::kError, e.what()};
        } catch (const std::exception& e) {
          return Outcome{Outcome::kOther, e.what()};
        } catch (...) {
          return Outcome{Outcome::kOther, "unknown"};
        }
        return Outcome{Outcome::kLoaded, ""};
      });
      ASSERT_TRUE(run.exited) << run.describe();
      if (name == kControl && std::string(reader) == "load_calibration") {
        EXPECT_EQ(run.outcome.kind, Outcome::kLoaded) << run.describe();
        continue;
      }
      EXPECT_EQ(run.outcome.kind, Outcome::kError) << run.describe();
      EXPECT_EQ(run.outcome.message.find('\n'), std::string::npos) << run.outcome.message;
      EXPECT_NE(run.outcome.message.find(path), std::string::npos) << run.outcome.message;
    }
  }
}

// Under a 1 GiB address-space limit every file still ends in an Error (or, the control, loads):
// no reader allocates what a header declares before it knows the file holds it.
TEST(BadInputs, ReadersStayWithinOneGibibyte) {
#ifdef DEPTHAVOID_TEST_ASAN
  GTEST_SKIP() << "AddressSanitizer reserves terabytes of address space: RLIMIT_AS cannot apply";
#else
  const rlim_t kOneGiB = rlim_t{1} << 30;
  for (const std::string& name : corpus()) {
    SCOPED_TRACE(name);
    const fs::path file = kCorpus / name;
    const ChildRun run = run_in_child([&] { return read_with_its_reader(file); }, kOneGiB);
    ASSERT_TRUE(run.exited) << run.describe();
    EXPECT_EQ(run.outcome.kind, name == kControl ? Outcome::kLoaded : Outcome::kError) << run.describe();
  }
#endif
}

// ---- through the command -----------------------------------------------------------------------

#ifdef DEPTHAVOID_CLI_PATH

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct CliRun {
  int code = -1;
  std::string out, err, command;
};

// The command with `args`, killed after 20 s (timeout(1)).
CliRun run_cli(const TempDir& dir, const std::vector<std::string>& args) {
  static std::atomic<int> counter{0};
  const int k = counter.fetch_add(1);
  const std::string out_path = dir.file("stdout_" + std::to_string(k)),
                    err_path = dir.file("stderr_" + std::to_string(k));
  CliRun r;
  r.command = "timeout -s KILL 20 " + shell_quote(DEPTHAVOID_CLI_PATH);
  for (const std::string& a : args) r.command += " " + shell_quote(a);
  const std::string full = r.command + " > " + shell_quote(out_path) + " 2> " + shell_quote(err_path) + " < /dev/null";
  const int status = std::system(full.c_str());
  r.code = status == -1 ? -1 : WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_text(out_path);
  r.err = read_text(err_path);
  return r;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

bool empty_or_absent(const fs::path& dir) { return !fs::exists(dir) || fs::is_empty(dir); }

// A valid depth file and left image of calib_ok.txt's size (40x21).
struct GoodInputs {
  std::string depth, left, right;
  explicit GoodInputs(const TempDir& dir)
      : depth(dir.file("good.dimg")), left(dir.file("left.png")), right(dir.file("right.png")) {
    DepthImage d(40, 21, 16 * 10);
    depthavoid::save_depth_image(depth, d);
    cv::Mat image(21, 40, CV_8UC1);
    cv::randu(image, 0, 255);
    cv::imwrite(left, image);
    cv::imwrite(right, image);
  }
};

TEST(BadInputsCli, EachFailsWithOneLineNamingTheFileAndNoOutput) {
  TempDir dir;
  const GoodInputs good(dir);
  const std::string calib_ok = (kCorpus / kControl).string();
  for (const std::string& name : corpus()) {
    SCOPED_TRACE(name);
    const std::string path = (kCorpus / name).string();
    std::vector<std::vector<std::string>> commands;
    switch (reader_of(name)) {
      case Reader::kDepthFile: commands.push_back({"depth", path, "--calib", calib_ok}); break;
      case Reader::kOpenCvCalibration:
      case Reader::kGeometryYaml:
      case Reader::kCalibration:
        commands.push_back({"depth", good.depth, "--calib", path});
        commands.push_back({"pair", good.left, good.right, "--calib", path, "--skip-rectification-check"});
        break;
      case Reader::kConfig:
        commands.push_back({"depth", good.depth, "--calib", calib_ok, "--config", path});
        commands.push_back(
            {"pair", good.left, good.right, "--calib", calib_ok, "--config", path, "--skip-rectification-check"});
        break;
      case Reader::kUnknown: ADD_FAILURE() << "no reader"; break;
    }
    for (std::vector<std::string> args : commands) {
      const fs::path out = dir.path() / ("out_" + name + "_" + args[0]);
      args.push_back("--out");
      args.push_back(out.string());
      const CliRun r = run_cli(dir, args);
      const std::vector<std::string> err = lines_of(r.err);
      if (name == kControl) {
        EXPECT_EQ(r.code, 0) << r.command << "\n" << r.err;
        EXPECT_EQ(lines_of(r.out).size(), 1u) << r.out;
        EXPECT_TRUE(fs::exists(out / "chain.png")) << "a 21-row picture must be drawn";
        continue;
      }
      EXPECT_EQ(r.code, 2) << r.command << "\n" << r.err;
      EXPECT_EQ(r.out, "") << r.command;
      ASSERT_EQ(err.size(), 1u) << r.command << "\nstderr: " << r.err;
      EXPECT_TRUE(starts_with(err[0], "depthavoid: error: ")) << err[0];
      EXPECT_NE(err[0].find(path), std::string::npos) << "does not name the file: " << err[0];
      EXPECT_TRUE(empty_or_absent(out)) << "left behind in --out: " << out;
    }
  }
}

// A sequence whose second depth file is bad: the first decision is printed, the error is a line
// of its own, and --out keeps no decisions.jsonl nor picture of the failed run.
TEST(BadInputsCli, SequenceWithABadFrameLeavesNoPartialOutput) {
  TempDir dir;
  const std::string calib_ok = (kCorpus / kControl).string();
  for (const std::string bad : {"pfm-1.pfm", "dimg-1.dimg", "kitti_png-1.png", "kitti_png-2.png"}) {
    SCOPED_TRACE(bad);
    const fs::path root = dir.path() / ("seq_" + bad);
    fs::create_directories(root / "depth");
    depthavoid::save_depth_image((root / "depth" / "0000.dimg").string(), DepthImage(40, 21, 16 * 10));
    fs::copy_file(kCorpus / bad, root / "depth" / ("0001" + fs::path(bad).extension().string()));
    const fs::path out = dir.path() / ("out_" + bad);
    const CliRun r = run_cli(dir, {"sequence", root.string(), "--calib", calib_ok, "--out", out.string()});
    EXPECT_EQ(r.code, 2) << r.command << "\n" << r.err;
    EXPECT_EQ(lines_of(r.out).size(), 1u) << r.out;
    const std::vector<std::string> err = lines_of(r.err);
    ASSERT_FALSE(err.empty());
    EXPECT_TRUE(starts_with(err.back(), "depthavoid: error: ")) << r.err;
    EXPECT_NE(err.back().find("0001"), std::string::npos) << r.err;
    EXPECT_TRUE(empty_or_absent(out)) << "left behind in --out: " << out;
  }
  // The good frames alone: decisions.jsonl and one picture per frame, no temporary left.
  const fs::path root = dir.path() / "seq_good";
  fs::create_directories(root / "depth");
  for (int k = 0; k < 3; ++k) {
    depthavoid::save_depth_image((root / "depth" / ("000" + std::to_string(k) + ".dimg")).string(),
                                 DepthImage(40, 21, static_cast<std::int16_t>(16 * (10 + k))));
  }
  const fs::path out = dir.path() / "out_good";
  const CliRun r = run_cli(dir, {"sequence", root.string(), "--calib", calib_ok, "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.command << "\n" << r.err;
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(out)) files.insert(e.path().filename().string());
  EXPECT_EQ(files, (std::set<std::string>{"decisions.jsonl", "chain_0000.png", "chain_0001.png", "chain_0002.png"}));
  EXPECT_EQ(lines_of(read_text(out / "decisions.jsonl")).size(), 3u);
}

#endif  // DEPTHAVOID_CLI_PATH

// ---- the limits around the corpus --------------------------------------------------------------

// Headers within the size limit (16384 x 16384) whose files hold a few bytes: an Error naming
// the declared size before anything of that size is allocated (checked under 1 GiB: a 16384²
// float image alone is 1 GiB).
TEST(BadInputsLimits, HeadersWithinTheLimitButShortFilesAreRefusedBeforeAllocating) {
  TempDir dir;
  auto write = [&](const std::string& name, const std::string& bytes) {
    const std::string path = dir.file(name);
    std::ofstream out(path, std::ios::binary);
    out << bytes;
    return path;
  };
  std::string png = read_text(kCorpus / "kitti_png-1.png");
  ASSERT_GT(png.size(), 24u);
  png[16] = png[20] = 0;  // IHDR 32768 -> 16384 (0x00004000)
  png[17] = png[21] = 0;
  png[18] = png[22] = 0x40;
  png[19] = png[23] = 0;
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {write("short.pfm", std::string("Pf\n16384 16384\n-1\n") + std::string(64, '\0')),
       {"truncated", "16384x16384", "64 bytes"}},
      {write("short.dimg", std::string("DEPTHAVOID-DIMG 1 16384 16384\n") + std::string(64, '\0')),
       {"truncated", "16384x16384", "64 bytes"}},
      {write("short.png", png), {"truncated PNG", "16384x16384"}},
  };
  const rlim_t limit = kAddressSpaceLimit;
  for (const auto& [path, fragments] : cases) {
    SCOPED_TRACE(path);
    expect_child_error(path, fragments, limit, [&] { (void)depthavoid::load_depth_image(path); });
  }
}

// read_image (the left images of the disk sources and of the command) decodes a PNG through the
// KITTI reader's bounded decoder: cv::imread allocated what kitti_png-1.png's IHDR declares
// (32768 x 32768 16-bit, 2 GiB) before looking at its 50 bytes (found by fuzz/fuzz_metric_png).
TEST(BadInputsLimits, ReadImageBoundsPngsBeforeDecoding) {
  const rlim_t limit = kAddressSpaceLimit;
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"kitti_png-1.png", {"IHDR width 32768", "16384"}},
      {"kitti_png-2.png", {"not 8-bit"}},
  };
  for (const auto& [name, fragments] : cases) {
    SCOPED_TRACE(name);
    const std::string path = (kCorpus / name).string();
    expect_child_error(path, fragments, limit, [&] { (void)depthavoid::read_image(path); });
  }
}

// Every KITTI value that loads saves back to the same d; the values that would not (v >= 65528,
// d = 4096) are refused by the load, naming the pixel.
TEST(BadInputsLimits, KittiRoundTripHoldsForEveryValueThatLoads) {
  TempDir dir;
  cv::Mat all(256, 256, CV_16UC1);
  for (int v = 0; v < 65536; ++v) all.at<std::uint16_t>(v / 256, v % 256) = static_cast<std::uint16_t>(v);
  const std::string path = dir.file("all.png");
  ASSERT_TRUE(cv::imwrite(path, all));
  depthavoid::test::expect_error([&] { (void)depthavoid::load_depth_image(path); },
                                 {path, "(248, 255)", "65528", "4096"});
  for (int v = 65528; v < 65536; ++v) all.at<std::uint16_t>(v / 256, v % 256) = 65527;
  ASSERT_TRUE(cv::imwrite(path, all));
  const DepthImage loaded = depthavoid::load_depth_image(path);
  const std::string again = dir.file("again.png");
  depthavoid::save_depth_image(again, loaded);
  const DepthImage back = depthavoid::load_depth_image(again);
  EXPECT_EQ(cv::countNonZero(loaded.mat() != back.mat()), 0);
  EXPECT_EQ(loaded.at(255, 255), 4095);
}

// The ring reaches at most 64 spacings: the largest allowed pattern is small and quick, one more
// is an Error; the corpus' ring (4096 px at spacing 1) is far beyond.
TEST(BadInputsLimits, TheRingIsBounded) {
  depthavoid::RingConfig c;
  c.step1_radius_px = 64;
  c.step1_spacing_px = 1;
  c.step2_radius_px = 4096;
  c.step2_spacing_px = 64;
  const auto start = std::chrono::steady_clock::now();
  const depthavoid::RingPattern p(c);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  EXPECT_LE(p.offsets(1).size(), 129u * 129u);
  EXPECT_LE(p.offsets(2).size(), 129u * 129u);
  c.step2_spacing_px = 63;  // 4096 / 63 = 65 spacings
  depthavoid::test::expect_error([&] { c.validate(); }, {"step2_radius_px", "65", "64"});
  c.step2_spacing_px = 64;
  c.step1_radius_px = 65;
  depthavoid::test::expect_error([&] { c.validate(); }, {"step1_radius_px", "65"});
}

// The geometry's ranges: a principal point far outside the image, a focal length far from the
// image size, a baseline of 1e300 m are refused; the bundled calibrations and from_fov pass.
TEST(BadInputsLimits, GeometryRanges) {
  const StereoGeometry good = StereoGeometry::from_fov(640, 480, 1.1, 0.3);
  struct Case {
    const char* field;
    std::function<void(StereoGeometry&)> spoil;
  };
  const Case cases[] = {
      {"cx_px", [](StereoGeometry& g) { g.cx_px = -1.5e308; }},
      {"cx_px", [](StereoGeometry& g) { g.cx_px = 640 + 4 * 640 + 1; }},
      {"cy_px", [](StereoGeometry& g) { g.cy_px = -4 * 640 - 1; }},
      {"focal_px", [](StereoGeometry& g) { g.focal_px = 1e300; }},
      {"focal_px", [](StereoGeometry& g) { g.focal_px = 640 * 4096.0 * 1.01; }},
      {"focal_px", [](StereoGeometry& g) { g.focal_px = 640 / 4096.0 / 1.01; }},
      {"baseline_m", [](StereoGeometry& g) { g.baseline_m = 1e300; }},
      {"baseline_m", [](StereoGeometry& g) { g.baseline_m = 1e-9; }},
      {"doffs_px", [](StereoGeometry& g) { g.doffs_px = -1e6; }},
      {"width", [](StereoGeometry& g) { g.width = depthavoid::kMaxImageSide + 1; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    StereoGeometry g = good;
    c.spoil(g);
    depthavoid::test::expect_error([&] { g.validate(); }, {std::string("StereoGeometry.") + c.field});
  }
  for (const auto& e : fs::recursive_directory_iterator(fs::path(DEPTHAVOID_SOURCE_DIR) / "examples" / "data")) {
    if (e.path().filename() != "calib.txt") continue;
    SCOPED_TRACE(e.path().string());
    EXPECT_NO_THROW(depthavoid::load_calibration(e.path().string()));
  }
  for (const double hfov : {1e-3, 0.5, 1.1, 2.0, 3.1}) {
    EXPECT_NO_THROW(StereoGeometry::from_fov(640, 480, hfov, 0.3)) << hfov;
  }
}

// The picture of an image of 1 to 20 rows, and of a geometry whose depths are all beyond
// infinity (doffs -1000 px) or enormous (a 1 km baseline with a long focal length): drawn, and
// quickly (the colour bar's ticks used to loop forever).
TEST(BadInputsLimits, PicturesOfTinyImagesAndInfiniteDepths) {
  struct Case {
    int width, height;
    double doffs_px, baseline_m, focal_factor;
  };
  const Case cases[] = {{40, 1, 0, 0.1, 1},      {40, 2, 0, 0.1, 1},      {3, 5, 0, 0.1, 1},      {40, 20, 0, 0.1, 1},
                        {40, 21, -1000, 0.1, 1}, {40, 21, 0, 1000, 4000}, {64, 48, -30000, 1, 1}, {1, 1, 0, 0.1, 1}};
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.width) + "x" + std::to_string(c.height) + " doffs " + std::to_string(c.doffs_px));
    const ChildRun run = run_in_child([c] {
      try {
        StereoGeometry g;
        g.width = c.width;
        g.height = c.height;
        g.focal_px = c.focal_factor * std::max(c.width, c.height);
        g.cx_px = 0.5 * (c.width - 1);
        g.cy_px = 0.5 * (c.height - 1);
        g.baseline_m = c.baseline_m;
        g.doffs_px = c.doffs_px;
        depthavoid::AvoiderConfig config;
        config.corridor.decision_distance_m = config.selection.target_distance_m = 5.0;
        config.corridor.radius_m = 0.2;
        config.corridor.near_distance_m = 1.0;
        config.selection.pyramid_top_level = 2;
        config.selection.quadtree.max_level = 2;
        config.selection.quadtree.min_level = 0;
        depthavoid::ObstacleAvoider avoider(g, config);
        DepthImage depth(c.width, c.height, 16 * 3);
        if (c.width > 2) depth.at(1, 0) = 0;
        cv::Mat left(c.height, c.width, CV_8UC1, cv::Scalar(90));
        depthavoid::Frame frame;
        frame.left = left;
        frame.depth = depth;
        const depthavoid::Decision d = avoider.process(frame);
        const cv::Mat picture = depthavoid::render_chain(left, depth, avoider, d);
        if (picture.empty() || picture.type() != CV_8UC3) return Outcome{Outcome::kOther, "no picture"};
        const depthavoid::DepthColorScale s = depthavoid::color_scale_for(depth, g);
        if (!(std::isfinite(s.near_m) && std::isfinite(s.far_m) && s.far_m > s.near_m)) {
          return Outcome{Outcome::kOther, "a colour scale that is not finite"};
        }
      } catch (const std::exception& e) {
        return Outcome{Outcome::kOther, e.what()};
      }
      return Outcome{Outcome::kLoaded, ""};
    });
    ASSERT_TRUE(run.exited) << run.describe();
    EXPECT_EQ(run.outcome.kind, Outcome::kLoaded) << run.describe();
  }
  // A corridor whose ellipse at τ is far larger than the picture (the paper model with τ = 1 mm
  // and r = 50 m: semi-axes of 5e4 · f px, beyond int): the picture is drawn without it.
  const ChildRun run = run_in_child([] {
    try {
      const StereoGeometry g = StereoGeometry::from_fov(64, 48, 1.1, 0.3);
      depthavoid::AvoiderConfig config;
      config.corridor.model = depthavoid::CorridorModel::kPaper;
      config.corridor.decision_distance_m = config.selection.target_distance_m = config.corridor.near_distance_m = 1e-3;
      config.corridor.radius_m = 50.0;
      depthavoid::ObstacleAvoider avoider(g, config);
      const DepthImage sky(64, 48, DepthImage::kInfinity);
      const cv::Mat left(48, 64, CV_8UC1, cv::Scalar(200));
      depthavoid::Frame frame;
      frame.left = left;
      frame.depth = sky;
      const depthavoid::Decision d = avoider.process(frame);
      if (d.hover()) return Outcome{Outcome::kOther, "expected a decision (an open sky)"};
      (void)depthavoid::render_chain(left, sky, avoider, d);
    } catch (const std::exception& e) {
      return Outcome{Outcome::kOther, e.what()};
    }
    return Outcome{Outcome::kLoaded, ""};
  });
  ASSERT_TRUE(run.exited) << run.describe();
  EXPECT_EQ(run.outcome.kind, Outcome::kLoaded) << run.describe();
}

// What the readers take that OpenCV's FileStorage writes: YAML (tested in test_calibration) and
// JSON, read by the io part's parser; and a config with a list in block style.
TEST(BadInputsLimits, OpenCvJsonCalibrationAndBlockLists) {
  TempDir dir;
  const std::string json = dir.file("stereo.json");
  {
    cv::FileStorage fs(json, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_JSON);
    const cv::Mat M = (cv::Mat_<double>(3, 3) << 500, 0, 320, 0, 500, 240, 0, 0, 1);
    fs << "M1" << M << "D1" << cv::Mat::zeros(1, 5, CV_64F) << "M2" << M << "D2" << cv::Mat::zeros(1, 5, CV_64F) << "R"
       << cv::Mat::eye(3, 3, CV_64F) << "T" << (cv::Mat_<double>(3, 1) << -0.12, 0, 0) << "image_width" << 640
       << "image_height" << 480;
  }
  const depthavoid::Calibration c = depthavoid::load_calibration(json);
  EXPECT_EQ(c.format, "opencv-stereo");
  EXPECT_NEAR(c.geometry.baseline_m, 0.12, 1e-9);
  EXPECT_EQ(c.geometry.width, 640);

  const std::string config = dir.file("block.yaml");
  {
    std::ofstream out(config);
    out << "# by hand\nmount:\n  t_vehicle_cam:\n    - 0.1\n    - 0\n    - -0.05\nvehicle: {max_speed_mps: 2.5, "
           "latency_s: 0.2}\n"
           "matcher:\n  algorithm: 'bm'   # quoted\n";
  }
  depthavoid::FileConfig fc;
  depthavoid::read_config(config, fc);
  EXPECT_DOUBLE_EQ(fc.avoider.mount.t_vehicle_cam.x(), 0.1);
  EXPECT_DOUBLE_EQ(fc.avoider.mount.t_vehicle_cam.z(), -0.05);
  EXPECT_DOUBLE_EQ(fc.avoider.vehicle.max_speed_mps, 2.5);
  EXPECT_EQ(fc.matcher.algorithm, depthavoid::MatcherAlgorithm::kBM);
}

// The YAML reader's own limits: nesting, size, and a few shapes that must be errors.
TEST(BadInputsLimits, YamlReaderLimits) {
  std::string deep;
  for (int i = 0; i < 100; ++i) deep += "[";
  depthavoid::test::expect_error([&] { (void)depthavoid::yaml::parse(deep); }, {"line 1", "nested deeper"});
  std::string block;
  for (int i = 0; i < 100; ++i) block += std::string(static_cast<size_t>(2 * i), ' ') + "k" + std::to_string(i) + ":\n";
  depthavoid::test::expect_error([&] { (void)depthavoid::yaml::parse(block); }, {"nested deeper"});
  const std::string big(depthavoid::kMaxTextFileBytes + 1, ' ');
  depthavoid::test::expect_error([&] { (void)depthavoid::yaml::parse(big); }, {"larger than"});
  TempDir dir;
  const std::string big_file = dir.file("big.yaml");
  {
    std::ofstream out(big_file);
    out << big;
  }
  depthavoid::FileConfig fc;
  depthavoid::test::expect_error([&] { depthavoid::read_config(big_file, fc); }, {big_file, "larger than"});
  for (const std::string& text :
       {std::string("a: &x 1\n"), std::string("a: |\n  x\n"), std::string("a: 1\n---\nb: 2\n"), std::string("a: \"x\n"),
        std::string("a:\n\t- 1\n"), std::string("a: [1, 2\n"), std::string("a: 1\na: 2\n"),
        std::string("{a: 1, a: 2}\n"), std::string("a: 1\n b: 2\n")}) {
    SCOPED_TRACE(text);
    depthavoid::test::expect_error([&] { (void)depthavoid::yaml::parse(text); }, {"line "});
  }
  const depthavoid::yaml::Node n =
      depthavoid::yaml::parse("%YAML:1.0\n---\na: 1\nb: [1., .5, -2e3, .inf]\nc: \"x # y\"\n");
  ASSERT_TRUE(n.is_map());
  EXPECT_TRUE(n.find("a")->is_integer());
  double v = 0;
  EXPECT_TRUE(n.find("b")->items[1].to_double(v));
  EXPECT_EQ(v, 0.5);
  EXPECT_TRUE(n.find("b")->items[3].to_double(v));
  EXPECT_TRUE(std::isinf(v));
  EXPECT_EQ(n.find("c")->text, "x # y");
  std::int64_t i = 0;
  EXPECT_FALSE(depthavoid::yaml::parse("a: 99999999999999999999\n").find("a")->to_int64(i));
}

// ---- the XML reader's bounds, the decoded PNG size, finite config values, vehicle limits and
// velocities at their extremes, the smallest corridor radius --------------------------------------

std::string xml_calibration(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<opencv_storage>\n" + body + "\n</opencv_storage>\n";
}

std::string write_file(TempDir& dir, const std::string& name, const std::string& bytes) {
  const std::string path = dir.file(name);
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  return path;
}

// The readers that hand an XML text to OpenCV: the OpenCV stereo reader, the geometry reader and
// load_calibration (which takes a text naming M1 for an OpenCV calibration).
const std::vector<std::pair<const char*, std::function<void(const std::string&)>>>& xml_readers() {
  static const std::vector<std::pair<const char*, std::function<void(const std::string&)>>> readers = {
      {"read_opencv_stereo_calibration",
       [](const std::string& p) { (void)depthavoid::read_opencv_stereo_calibration(p); }},
      {"read_geometry_yaml", [](const std::string& p) { (void)depthavoid::read_geometry_yaml(p); }},
      {"load_calibration", [](const std::string& p) { (void)depthavoid::load_calibration(p); }},
  };
  return readers;
}

// OpenCV's XML parser is recursive (22 000 nested elements overflowed its stack) and its maps and
// sequences are linear lists: the nesting depth and the number of elements are bounded before it
// parses, through every reader that hands it XML. At the limits the text is parsed (and refused
// for what it lacks, not for its shape); one beyond, it is refused before OpenCV sees it.
TEST(BadInputsLimits, XmlNestingAndElementCountAreBoundedBeforeOpenCvParses) {
  TempDir dir;
  auto nested = [](int levels) {
    std::string open, close;
    for (int i = 0; i < levels; ++i) {
      open += "<M1>";
      close = "</M1>" + close;
    }
    return open + "1" + close;
  };
  auto keys = [](long count) {
    std::string body;
    for (long i = 0; i < count; ++i) body += "<k" + std::to_string(i) + ">1</k" + std::to_string(i) + ">";
    return body;
  };
  // Elements below <opencv_storage> are nodes below the root: kMaxYamlDepth levels are the YAML
  // reader's limit; the root counts as one element.
  const std::string deep_ok = write_file(dir, "deep_ok.xml", xml_calibration(nested(depthavoid::kMaxYamlDepth)));
  const std::string deep = write_file(dir, "deep.xml", xml_calibration(nested(depthavoid::kMaxYamlDepth + 1)));
  const std::string many_ok =
      write_file(dir, "many_ok.xml", xml_calibration("<M1>1</M1>" + keys(depthavoid::kMaxXmlElements - 2)));
  const std::string many =
      write_file(dir, "many.xml", xml_calibration("<M1>1</M1>" + keys(depthavoid::kMaxXmlElements - 1)));
  for (const auto& [reader, read] : xml_readers()) {
    SCOPED_TRACE(reader);
    for (const std::string& path : {deep_ok, many_ok}) {
      SCOPED_TRACE(path);
      const std::string m = depthavoid::test::error_message([&] { read(path); });
      EXPECT_NE(m.find(path), std::string::npos) << m;
      EXPECT_EQ(m.find("nested deeper"), std::string::npos) << m;
      EXPECT_EQ(m.find("XML elements"), std::string::npos) << m;
    }
    expect_child_error(deep, {"malformed", "line 3", "nested deeper than 32 levels"}, 0, [&] { read(deep); });
    expect_child_error(many, {"malformed", "line 3", "more than 16384 XML elements"}, 0, [&] { read(many); });
    const std::string corpus_file = (kCorpus / "opencv_calib-xml_nesting_22000.yml").string();
    expect_child_error(corpus_file, {"nested deeper than 32 levels"}, 0, [&] { read(corpus_file); });
  }
  // Comments, the prolog and closed elements open no level.
  std::string flat = "<!-- <a><b><c> -->";
  for (int i = 0; i < 100; ++i) flat += "<e" + std::to_string(i) + ">1</e" + std::to_string(i) + "><!-- <d> -->";
  const std::string flat_path = write_file(dir, "flat.xml", xml_calibration(flat));
  const std::string m =
      depthavoid::test::error_message([&] { (void)depthavoid::read_opencv_stereo_calibration(flat_path); });
  EXPECT_EQ(m.find("nested deeper"), std::string::npos) << m;
  EXPECT_NE(m.find("'M1'"), std::string::npos) << m;
}

// The largest XML texts the reader takes (1 MiB): a map of kMaxXmlElements keys and a sequence of
// half a million values are read once each (iterators, not n[key] and n[i], which search from the
// collection's start) and refused for what they lack, well within the watchdog.
TEST(BadInputsLimits, LargeXmlMapsAndSequencesAreReadInOnePass) {
  TempDir dir;
  std::string map_body;
  for (long i = 0; i < depthavoid::kMaxXmlElements - 1; ++i)
    map_body += "<k" + std::to_string(i) + ">1</k" + std::to_string(i) + ">";
  std::string seq_body = "<a>";
  while (seq_body.size() < depthavoid::kMaxTextFileBytes - 200) seq_body += "1 ";
  seq_body += "</a>";
  for (const auto& [name, body] : {std::pair<std::string, const std::string&>{"map.xml", map_body},
                                   std::pair<std::string, const std::string&>{"seq.xml", seq_body}}) {
    SCOPED_TRACE(name);
    const std::string path = write_file(dir, name, xml_calibration(body));
    ASSERT_LE(fs::file_size(path), depthavoid::kMaxTextFileBytes);
    expect_child_error(path, {"'M1'"}, 0, [&] { (void)depthavoid::read_opencv_stereo_calibration(path); });
  }
}

// A PNG of the given header, with a palette and a one-entry tRNS where asked, and a few bytes of
// IDAT (CRCs correct; the reader refuses the header before any decoding).
std::string png_with_header(std::uint32_t width, std::uint32_t height, int bit_depth, int colour_type, bool trns) {
  auto u32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
                       static_cast<char>(v)};
  };
  auto crc32 = [](const std::string& bytes) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (const char ch : bytes) {
      c ^= static_cast<unsigned char>(ch);
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c ^ 0xFFFFFFFFu;
  };
  auto chunk = [&](const std::string& type, const std::string& data) {
    return u32(static_cast<std::uint32_t>(data.size())) + type + data + u32(crc32(type + data));
  };
  std::string ihdr = u32(width) + u32(height);
  ihdr += {static_cast<char>(bit_depth), static_cast<char>(colour_type), 0, 0, 0};
  std::string png = "\x89PNG\r\n\x1A\n" + chunk("IHDR", ihdr);
  if (colour_type == 3) png += chunk("PLTE", std::string(6, '\x7F'));
  if (trns) png += chunk("tRNS", colour_type == 3 ? std::string(1, '\0') : std::string(colour_type == 2 ? 6 : 2, '\0'));
  png += chunk("IDAT", std::string(64, '\0')) + chunk("IEND", "");
  return png;
}

// The decoded size is what OpenCV allocates: 4 channels for palette or RGB with tRNS, grey +
// alpha and RGBA, 3 for palette and RGB, 1 for grey; bit depths below 8 become 8. At 16384² px,
// everything above one 16-bit channel (512 MiB) is refused before decoding — also by read_image —
// under a 1 GiB address-space limit; a header within it goes on to the compressed-size check.
TEST(BadInputsLimits, PngsAreBoundedByTheSizeOpenCvDecodesThemTo) {
  const rlim_t limit = kAddressSpaceLimit;
  TempDir dir;
  const std::uint32_t side = 16384;
  struct Case {
    const char* name;
    int bit_depth, colour_type;
    bool trns;
    long long decoded;  // bytes, or 0: within the bound
  };
  const std::vector<Case> cases = {
      {"palette1_trns.png", 1, 3, true, 4LL * side * side},
      {"palette1.png", 1, 3, false, 3LL * side * side},
      {"palette8_trns.png", 8, 3, true, 4LL * side * side},
      {"rgb8.png", 8, 2, false, 3LL * side * side},
      {"rgb8_trns.png", 8, 2, true, 4LL * side * side},
      {"grey_alpha8.png", 8, 4, false, 4LL * side * side},
      {"rgba8.png", 8, 6, false, 4LL * side * side},
      {"grey16.png", 16, 0, false, 0},
      {"grey1.png", 1, 0, false, 0},
      {"grey8_trns.png", 8, 0, true, 0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = write_file(dir, c.name, png_with_header(side, side, c.bit_depth, c.colour_type, c.trns));
    if (c.decoded > 0) {
      const std::vector<std::string> fragments = {"16384x16384", "decodes to " + std::to_string(c.decoded) + " bytes",
                                                  "512 MiB"};
      expect_child_error(path, fragments, limit, [&] { (void)depthavoid::load_depth_image(path); });
      expect_child_error(path, fragments, limit, [&] { (void)depthavoid::read_image(path); });
    } else {
      expect_child_error(path, {"truncated PNG", "16384x16384"}, limit,
                         [&] { (void)depthavoid::load_depth_image(path); });
    }
  }
}

// No config number may be infinite or NaN: each is refused on read, naming the key and its line
// (`-.inf` was accepted and written back as `-inf`, which does not read); the writer spells the
// non-finite values as YAML does.
TEST(BadInputsLimits, ConfigNumbersMustBeFinite) {
  TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"corridor:\n  decision_distance_m: .inf\n", "'corridor.decision_distance_m' = .inf"},
      {"stages:\n  tracker:\n    max_forward_backward_error_px: -.inf\n",
       "'stages.tracker.max_forward_backward_error_px' = -.inf"},
      {"selection:\n  cost:\n    distance_per_m: .nan\n", "'selection.cost.distance_per_m' = .nan"},
      {"vehicle:\n  latency_s: -.Inf\n", "'vehicle.latency_s' = -.Inf"},
  };
  for (const auto& [text, named] : cases) {
    SCOPED_TRACE(text);
    const std::string path = write_file(dir, "c.yaml", text);
    depthavoid::FileConfig fc;
    depthavoid::test::expect_error([&] { depthavoid::read_config(path, fc); }, {path, named, "a finite number"});
  }
  depthavoid::FileConfig fc;
  fc.avoider.stages.tracker.max_forward_backward_error_px = -std::numeric_limits<double>::infinity();
  fc.avoider.selection.cost.distance_per_m = std::numeric_limits<double>::quiet_NaN();
  const std::string yaml = depthavoid::config_to_yaml(fc);
  EXPECT_NE(yaml.find("max_forward_backward_error_px: -.inf"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("distance_per_m: .nan"), std::string::npos) << yaml;
  // A config that reads writes back to one that reads to the same text.
  const std::string path = write_file(dir, "default.yaml", depthavoid::config_to_yaml(depthavoid::FileConfig{}));
  depthavoid::FileConfig back;
  depthavoid::read_config(path, back);
  EXPECT_EQ(depthavoid::config_to_yaml(back), depthavoid::config_to_yaml(depthavoid::FileConfig{}));
}

// The vehicle limits have stated ranges (a subnormal acceleration validated, then made the turn
// onto a ray last forever and process() throw a corridor-radius Error).
TEST(BadInputsLimits, VehicleLimitsHaveStatedRanges) {
  using depthavoid::VehicleLimits;
  struct Bad {
    const char* field;
    std::function<void(VehicleLimits&)> set;
  };
  const std::vector<Bad> bad = {
      {"max_acceleration_mps2", [](VehicleLimits& l) { l.max_acceleration_mps2 = 5e-324; }},
      {"max_acceleration_mps2", [](VehicleLimits& l) { l.max_acceleration_mps2 = 0.0099; }},
      {"max_acceleration_mps2", [](VehicleLimits& l) { l.max_acceleration_mps2 = 101; }},
      {"max_speed_mps", [](VehicleLimits& l) { l.max_speed_mps = 1e-300; }},
      {"max_speed_mps", [](VehicleLimits& l) { l.max_speed_mps = 100.5; }},
      {"max_speed_mps", [](VehicleLimits& l) { l.max_speed_mps = std::numeric_limits<double>::quiet_NaN(); }},
      {"latency_s", [](VehicleLimits& l) { l.latency_s = -1e-9; }},
      {"latency_s", [](VehicleLimits& l) { l.latency_s = 10.5; }},
  };
  for (const Bad& b : bad) {
    VehicleLimits l;
    b.set(l);
    depthavoid::test::expect_error([&] { l.validate(); }, {b.field, "out of range"});
    depthavoid::AvoiderConfig c;
    c.vehicle = l;
    depthavoid::test::expect_error([&] { c.validate(); }, {b.field, "out of range"});
  }
  VehicleLimits edges;
  for (const double speed : {VehicleLimits::kMinSpeedMps, VehicleLimits::kMaxSpeedMps}) {
    for (const double acc : {VehicleLimits::kMinAccelerationMps2, VehicleLimits::kMaxAccelerationMps2}) {
      for (const double latency : {0.0, VehicleLimits::kMaxLatencyS}) {
        edges = {speed, acc, latency};
        EXPECT_NO_THROW(edges.validate());
      }
    }
  }
}

// A frame velocity faster than kMaxVehicleSpeedMps is an input Error naming it (it made the
// corridor radius infinite or NaN deep inside process(), and render_chain after it); up to it, with every combination of the
// vehicle limits' extremes and the oldest frame, every frame gives a decision with finite targets,
// through process() and through render_chain.
TEST(BadInputsLimits, ExtremeVelocitiesGiveAnErrorNamingThemOrADecision) {
  const StereoGeometry g = depthavoid::test::paper_rig(160, 120);
  const cv::Mat left = depthavoid::test::textured_image(160, 120, 7);
  DepthImage depth(160, 120, depthavoid::test::code_of_depth(g, 40.0));
  for (int y = 40; y < 80; ++y) {
    for (int x = 60; x < 100; ++x) depth.at(x, y) = depthavoid::test::code_of_depth(g, 12.0);
  }
  const std::vector<Eigen::Vector3d> too_fast = {
      {1e200, 0, 0}, {0, 0, 1e160}, {0, 0, 1e300}, {0, -1000.5, 0}, {600, 0, 900}};
  for (const Eigen::Vector3d& v : too_fast) {
    for (const bool in_vehicle_frame : {false, true}) {
      SCOPED_TRACE(::testing::Message() << v.transpose() << (in_vehicle_frame ? " v_vehicle" : " v_cam"));
      depthavoid::ObstacleAvoider avoider(g, depthavoid::AvoiderConfig{});
      depthavoid::Frame frame;
      frame.depth = depth;
      frame.left = left;
      if (in_vehicle_frame) {
        frame.v_vehicle = v;
      } else {
        frame.v_cam = v;
      }
      depthavoid::test::expect_error([&] { (void)avoider.process(frame); },
                                     {in_vehicle_frame ? "frame.v_vehicle" : "frame.v_cam", "faster than 1000 m/s"});
    }
  }
  const double s = depthavoid::kMaxVehicleSpeedMps / std::sqrt(3.0) * (1 - 1e-12);
  const std::vector<Eigen::Vector3d> fastest = {{depthavoid::kMaxVehicleSpeedMps, 0, 0},
                                                {0, 0, depthavoid::kMaxVehicleSpeedMps},
                                                {0, 0, -depthavoid::kMaxVehicleSpeedMps},
                                                {s, -s, s},
                                                {-s, s, -s},
                                                {0, 0, 0}};
  using depthavoid::VehicleLimits;
  for (const double speed : {VehicleLimits::kMinSpeedMps, VehicleLimits::kMaxSpeedMps}) {
    for (const double acc : {VehicleLimits::kMinAccelerationMps2, VehicleLimits::kMaxAccelerationMps2}) {
      for (const double latency : {0.0, VehicleLimits::kMaxLatencyS}) {
        depthavoid::AvoiderConfig c;
        c.vehicle = {speed, acc, latency};
        c.frames.max_age_s = 3600.0;
        for (const Eigen::Vector3d& v : fastest) {
          SCOPED_TRACE(::testing::Message()
                       << "v " << v.transpose() << " limits " << speed << " " << acc << " " << latency);
          depthavoid::ObstacleAvoider avoider(g, c);
          depthavoid::Frame frame;
          frame.depth = depth;
          frame.left = left;
          frame.v_cam = v;
          frame.timestamp_s = 1.0;
          frame.now_s = 1.0 + 3600.0;
          depthavoid::Decision d;
          ASSERT_NO_THROW(d = avoider.process(frame));
          EXPECT_TRUE(d.target_cam.allFinite());
          EXPECT_TRUE(d.target_vehicle.allFinite());
          EXPECT_TRUE(std::isfinite(d.decision_distance_m) || d.source == depthavoid::DecisionSource::kHover);
          ASSERT_NO_THROW((void)depthavoid::render_chain(left, depth, avoider, d));
        }
      }
    }
  }
}

// The brute-force references are exact where the pyramid search is, down to r = 0: an obstacle on
// the ray itself blocks (or, beyond tau, bounds the free distance) in both, one pixel beside it in
// neither (at r = 0 the reference put the ray pixel's own point ~1e-16 Z off its normalised axis
// and said "free at infinity" where the search said 73.69 m; near DBL_MIN its squares underflowed).
TEST(BadInputsLimits, TheBruteForceReferencesAreExactAtDegenerateRadii) {
  const StereoGeometry g = depthavoid::test::paper_rig(96, 72);
  for (const double r :
       {0.0, std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(), 1e-300, 1e-9}) {
    for (const double z_obstacle : {73.69, 12.0}) {
      for (const bool on_axis : {true, false}) {
        for (const auto model : {depthavoid::CorridorModel::kSafe, depthavoid::CorridorModel::kPaper}) {
          SCOPED_TRACE(::testing::Message() << "r " << r << " Z " << z_obstacle << (on_axis ? " on" : " beside")
                                            << " the axis, " << depthavoid::to_string(model));
          DepthImage depth(96, 72, DepthImage::kInfinity);  // sky: seen, never an obstacle
          const std::int16_t code = depthavoid::test::code_of_depth(g, z_obstacle);
          depth.at(on_axis ? 40 : 41, 30) = code;
          const depthavoid::DisparityPyramid pyramid(depth, 3);
          const depthavoid::CorridorQuery q{40, 30, r, 30.0};
          depthavoid::CorridorConfig rule;
          rule.near_distance_m = 5.0;
          rule.model = model;
          const depthavoid::CorridorResult fast = depthavoid::test_corridor(pyramid, g, rule, q);
          const depthavoid::CorridorResult slow = depthavoid::test_corridor_brute_force(depth, g, rule, q);
          const bool blocks = on_axis && z_obstacle <= q.decision_distance_m;
          EXPECT_EQ(fast.free, !blocks);
          EXPECT_EQ(slow.free, !blocks);
          if (!blocks) {
            const double expected =
                on_axis ? depthavoid::detail::depth_of(code, g) : std::numeric_limits<double>::infinity();
            EXPECT_EQ(fast.obstacle_distance_m, expected);
            EXPECT_EQ(slow.obstacle_distance_m, expected);
          }
        }
      }
    }
  }
  // The references' distance is the distance from the ray's line, to rounding.
  std::mt19937_64 rng = depthavoid::test::rng(26);
  std::uniform_real_distribution<double> px(-50.0, 150.0), depth_m(0.1, 200.0);
  for (int k = 0; k < 2000; ++k) {
    const double xp = px(rng), yp = px(rng), x = px(rng), y = px(rng), z = depth_m(rng);
    const Eigen::Vector3d u = g.point_from_pixel(xp, yp, 1.0).normalized();
    const double exact = depthavoid::distance_from_ray_line(g.point_from_pixel(x, y, z), u);
    EXPECT_NEAR(depthavoid::pixel_distance_from_ray_line(g, xp, yp, x, y, z), exact, 1e-12 * (1.0 + z));
  }
  EXPECT_EQ(depthavoid::pixel_distance_from_ray_line(g, 40.25, 30.5, 40.25, 30.5, 73.69), 0.0);
}

}  // namespace
