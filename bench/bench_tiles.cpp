// Suite "tiles" (issue 16): a seeded synthetic terrain with buildings (20 million points, 1
// million with -quick), written as a binary PCD in chunks, projected by pss_project untiled
// (when the memory allows) and by pss_tiles with 1 and 2 ranks (mpirun --oversubscribe), one
// thread per process, with -radius and without the bias correction (what pss_tiles makes exact
// without normals).
//   BENCH tiles case=terrain points=<n> ranks=<r> seconds=<t> pts_per_s=<v>
//         peak_rss_mb_per_rank=<v> untiled_seconds=<t> identical=<0|1>
// peak_rss_mb_per_rank: the largest resident set of any process of the run (wait4 of the
// launcher: the largest of its reaped descendants). identical: the tiled output file equals
// the untiled one byte for byte (0 when there is no untiled run).
#include "bench_common.h"

#include <pss/io/cloud_io.h>
#include <pss/io/cloud_reader.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/point_types.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

/** Writes n points of a terrain with buildings to \a path (binary PCD, chunk by chunk): rolling
 *  ground z = 6 sin(x / 90) cos(y / 70) + 0.3 sin(x / 7) on a jittered 0.5 m grid, flat roofs
 *  (6 to 25 m up) on a seeded set of 12 to 40 m boxes covering about a fifth of the area,
 *  noise 2 cm, coordinates of a UTM zone. */
void writeTerrain(const std::string& path, std::size_t n, unsigned seed) {
  const double spacing = 0.5;
  const std::size_t side = static_cast<std::size_t>(std::ceil(std::sqrt(double(n))));
  const double extent = side * spacing;
  std::mt19937_64 rng(seed);
  struct Box {
    double x0, y0, x1, y1, z;
  };
  std::vector<Box> boxes;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t nb = static_cast<std::size_t>(extent * extent * 0.2 / (26.0 * 26.0));
  for (std::size_t b = 0; b < nb; ++b) {
    const double w = 12 + 28 * u(rng), h = 12 + 28 * u(rng), x = u(rng) * (extent - w), y = u(rng) * (extent - h);
    boxes.push_back({x, y, x + w, y + h, 6 + 19 * u(rng)});
  }
  // Buildings by grid cell of 64 m for the lookup.
  const double cell = 64.0;
  const std::size_t nc = static_cast<std::size_t>(std::ceil(extent / cell)) + 1;
  std::vector<std::vector<int>> grid(nc * nc);
  for (std::size_t b = 0; b < boxes.size(); ++b)
    for (std::size_t j = static_cast<std::size_t>(boxes[b].y0 / cell); j <= static_cast<std::size_t>(boxes[b].y1 / cell); ++j)
      for (std::size_t i = static_cast<std::size_t>(boxes[b].x0 / cell); i <= static_cast<std::size_t>(boxes[b].x1 / cell); ++i)
        grid[j * nc + i].push_back(static_cast<int>(b));
  pcl::PointCloud<pcl::PointXYZ> layout_cloud;
  layout_cloud.push_back(pcl::PointXYZ());
  pcl::PCLPointCloud2 layout;
  pss::io::toPackedCloud2(layout_cloud, layout);
  layout.width = static_cast<std::uint32_t>(n);
  layout.height = 1;
  layout.data.clear();
  pss::io::saveBinaryPcdStreamed(path, layout, pss::io::SaveOptions(), [&](std::ostream& out) {
    std::normal_distribution<double> noise(0.0, 0.02);
    std::vector<float> buf;
    buf.reserve(3 * 65536);
    for (std::size_t k = 0; k < n; ++k) {
      const double x = (k % side + 0.8 * (u(rng) - 0.5)) * spacing, y = (k / side + 0.8 * (u(rng) - 0.5)) * spacing;
      double z = 6 * std::sin(x / 90) * std::cos(y / 70) + 0.3 * std::sin(x / 7);
      const std::size_t ci = std::min(nc - 1, static_cast<std::size_t>(std::max(0.0, x) / cell)),
                        cj = std::min(nc - 1, static_cast<std::size_t>(std::max(0.0, y) / cell));
      for (int b : grid[cj * nc + ci])
        if (x >= boxes[b].x0 && x <= boxes[b].x1 && y >= boxes[b].y0 && y <= boxes[b].y1) z = std::max(z, boxes[b].z);
      buf.push_back(static_cast<float>(480000.0 + x));
      buf.push_back(static_cast<float>(5400000.0 + y));
      buf.push_back(static_cast<float>(300.0 + z + noise(rng)));
      if (buf.size() == buf.capacity() || k + 1 == n) {
        out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size() * sizeof(float)));
        buf.clear();
      }
    }
  });
}

struct Run {
  int code = -1;
  double seconds = 0.0;
  double peak_mb = 0.0;
};

/** Runs \a args (argv[0] a path), stdout and stderr to \a log; wall time and the largest
 *  resident set of the process tree. */
Run runCommand(const std::vector<std::string>& args, const std::string& log) {
  Run r;
  const double t0 = now();
  const pid_t pid = fork();
  if (pid == 0) {
    std::FILE* f = std::fopen(log.c_str(), "w");
    if (f) {
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
    }
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  rusage ru;
  std::memset(&ru, 0, sizeof ru);
  if (pid > 0 && wait4(pid, &status, 0, &ru) == pid) {
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.peak_mb = ru.ru_maxrss / 1024.0;
  }
  r.seconds = now() - t0;
  return r;
}

bool sameFile(const std::string& a, const std::string& b) {
  std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
  if (!fa || !fb) return false;
  std::vector<char> ba(1 << 20), bb(1 << 20);
  while (true) {
    fa.read(ba.data(), ba.size());
    fb.read(bb.data(), bb.size());
    if (fa.gcount() != fb.gcount() || std::memcmp(ba.data(), bb.data(), fa.gcount()) != 0) return false;
    if (fa.gcount() == 0) return true;
  }
}

}  // namespace

int runTiles(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  if (!so.only.empty() && so.only != "terrain") return 0;
  if (std::string(PSS_BENCH_TILES_EXE).empty()) {
    std::fprintf(stderr, "[tiles] pss_tiles was not built (no MPI): suite skipped\n");
    return 0;
  }
  const std::size_t n = so.quick ? 1000000 : 20000000;
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("pss_bench_tiles_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string in = (dir / "terrain.pcd").string();
  double t = now();
  writeTerrain(in, n, 20261222);
  std::fprintf(stderr, "[tiles] wrote %zu points to %s in %.1f s\n", n, in.c_str(), now() - t);
  // One thread per process everywhere: 1 rank against 2 ranks measures what the ranks add.
  const std::vector<std::string> options = {"-radius", "1.5", "-no_bias_correction", "-threads", "1"};
  // Untiled where the memory allows (pss_project holds the cloud and its surface: ~0.5 KB a point).
  long pages = sysconf(_SC_AVPHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  const double avail_mb = double(pages) * double(page) / 1048576.0;
  double untiled = std::numeric_limits<double>::quiet_NaN();
  const std::string ref = (dir / "untiled.pcd").string();
  if (avail_mb > n * 512.0 / 1048576.0) {
    std::vector<std::string> a = {PSS_BENCH_PROJECT_EXE, in, ref};
    a.insert(a.end(), options.begin(), options.end());
    const Run r = runCommand(a, (dir / "untiled.log").string());
    if (r.code == 0) untiled = r.seconds;
    std::fprintf(stderr, "[tiles] untiled: %.1f s, peak %.0f MB, exit %d\n", r.seconds, r.peak_mb, r.code);
  }
  for (int ranks : {1, 2}) {
    const std::string out = (dir / ("tiled_" + std::to_string(ranks) + ".pcd")).string();
    std::vector<std::string> a;
    if (ranks > 1) a = {PSS_BENCH_MPIRUN_EXE, "--allow-run-as-root", "--oversubscribe", "-np", std::to_string(ranks)};
    a.push_back(PSS_BENCH_TILES_EXE);
    a.insert(a.end(), {"project", in, out});
    a.insert(a.end(), options.begin(), options.end());
    const Run r = runCommand(a, (dir / ("tiled_" + std::to_string(ranks) + ".log")).string());
    const bool identical = r.code == 0 && std::isfinite(untiled) && sameFile(out, ref);
    std::printf("BENCH tiles case=terrain points=%zu ranks=%d seconds=%s pts_per_s=%s peak_rss_mb_per_rank=%s "
                "untiled_seconds=%s identical=%d\n",
                n, ranks, fmt(r.seconds).c_str(), fmt(r.code == 0 ? double(n) / r.seconds : 0.0).c_str(),
                fmt(r.peak_mb).c_str(), fmt(untiled).c_str(), identical ? 1 : 0);
    std::fflush(stdout);
    {
      // Where rank 0's time went (pss_tiles's last summary line).
      std::ifstream log(dir / ("tiled_" + std::to_string(ranks) + ".log"));
      for (std::string line; std::getline(log, line);)
        if (line.find("Time by stage") != std::string::npos) {
          std::string plain;  // without the colour codes of the console under mpirun
          for (std::size_t i = 0; i < line.size(); ++i) {
            if (line[i] == '\x1b') {
              while (i < line.size() && line[i] != 'm') ++i;
              continue;
            }
            plain += line[i];
          }
          std::fprintf(stderr, "[tiles] %d rank%s: %s\n", ranks, ranks == 1 ? "" : "s", plain.c_str());
        }
    }
    if (r.code != 0) std::fprintf(stderr, "[tiles] pss_tiles on %d ranks failed (exit %d): see %s\n", ranks, r.code,
                                  (dir / ("tiled_" + std::to_string(ranks) + ".log")).string().c_str());
    fs::remove(out);
  }
  fs::remove_all(dir);
  return 0;
}

}  // namespace bench
}  // namespace pss
