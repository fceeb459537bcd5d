// pss_bench <suite> [options]: side-by-side benchmarks of PSS against PCL's nearest peers.
// Each suite prints one "BENCH <suite> ..." result line per case and thread count.
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <string>

namespace pss {
namespace bench {
int runProjection(int argc, char** argv);
int runEllipsoids(int argc, char** argv);
int runCompact(int argc, char** argv);
int runRender(int argc, char** argv);
int runMesh(int argc, char** argv);
int runReduction(int argc, char** argv);
int runFloaters(int argc, char** argv);
int runFidelity(int argc, char** argv);
int runDisplay(int argc, char** argv);
int runComplex(int argc, char** argv);
int runTiles(int argc, char** argv);
}  // namespace bench
}  // namespace pss

int main(int argc, char** argv) {
  const std::map<std::string, std::function<int(int, char**)>> suites = {
      {"projection", pss::bench::runProjection},
      {"ellipsoids", pss::bench::runEllipsoids},
      {"compact", pss::bench::runCompact},
      {"render", pss::bench::runRender},
      {"mesh", pss::bench::runMesh},
      {"reduction", pss::bench::runReduction},
      {"floaters", pss::bench::runFloaters},
      {"fidelity", pss::bench::runFidelity},
      {"display", pss::bench::runDisplay},
      {"complex", pss::bench::runComplex},
      {"tiles", pss::bench::runTiles},
  };
  if (argc < 2 || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "--help")) {
    std::printf("Usage: pss_bench <suite> [-quick]\n  suites:");
    for (const auto& s : suites) std::printf(" %s", s.first.c_str());
    std::printf(" all\n  -quick         smaller clouds (a smoke run, not for the record)\n"
                "  -case NAME     only this case\n  -repeats N     best of N runs per measurement (default 3)\n"
                "  -no_curvature  projection: skip the extra run with principal curvatures\n"
                "  -no_quality    render: skip the render_quality lines\n"
                "  -quality_only  render: only the render_quality lines\n"
                "  -diagnose N    render: list N differing pixels and which heuristic makes the difference\n"
                "  -no_safeguards render: the fast path without march_failed_runs and front_restart\n"
                "  render_quality: the fast path (plane iteration) against the reference (march) on one frame;\n"
                "    differing_pixels = fraction of pixels where hit/miss differs, or both hit at depths more\n"
                "    than 1e-3 h apart (h the typical support radius), or the shaded grey level\n"
                "    255 (0.15 + 0.85 |n^T d|) differs by more than 4\n");
    return argc < 2 ? 1 : 0;
  }
  const std::string name = argv[1];
  if (name == "all") {
    int rc = 0;
    for (const auto& s : suites) rc |= s.second(argc - 1, argv + 1);
    return rc;
  }
  auto it = suites.find(name);
  if (it == suites.end()) {
    std::fprintf(stderr, "pss_bench: unknown suite '%s' (try -h)\n", name.c_str());
    return 1;
  }
  return it->second(argc - 1, argv + 1);
}
