// pss_tiles reduce / resample: pss_reduce (proxy reduction, seed 8.3.2) and pss_resample
// (floaters, seed 8.3.3) per tile, with ownership by interior (issue 16). A fragment of
// pss_tiles.cpp, included inside its anonymous namespace before runRoot: it uses the tool's
// rounds, cuts and dynamic queue.
//
// Not exact (unlike project / ellipsoids / mesh): both modules are global optimisations (VSA
// flooding and Lloyd rounds; a particle system). Every tile runs the module on its points
// (interior + halo) and keeps the outputs whose position lies in its column (grid.tileOf); the
// parts are merged by tile, then in the module's order. The result depends on the tile size,
// never on the rank count or the threads.
//
// Halos, from the math (fixed, or -halo; after the run every kept output's reach is compared
// with the halo and those beyond it are counted and reported, not widened: the largest
// proxies and the floaters of flat parts, lfs up to half the diagonal, reach across the cloud):
//  - reduce (phase 6): a proxy is flooded from the kNN graph around it and refitted to its
//    region and the regions next to it: what decides a proxy lies within about two region
//    radii of its centre. Halo: 3 region radii of the global target, sqrt(area / (pi target)),
//    so that a proxy at the border of the interior has its region and the ring around it.
//    Reach of a kept proxy: 2 a1 (its tangential half-axis covers its region).
//  - resample (phase 8): the repulsion of a floater is Gaussian with sigma = d / 2 (d = rho x
//    lfs, its spacing), negligible beyond 3 sigma = 1.5 d; the artificial border of a tile's
//    surface disturbs the packing about one more spacing inwards, and the lfs Lipschitz bound
//    and the input surface's supports reach less far. Halo: 3 d at the lfs min(lfs_max,
//    4 lfs_min) (the median lfs of samp11 is 3.3 lfs_min). Reach of a kept floater: 3 d.
//  - phase 7 (the nearest spacing) is exact: its halo is checked per point and widened.
// Global parameters (the whole cloud's, never a tile's):
//  - reduce: the target count (-target, or -ratio x the finite points; default 1 %) is the
//    whole cloud's; each tile gets target x (its loaded points / finite points), so that the
//    proxy density follows the whole run's, then once more scaled so that its interior keeps
//    its share, target x (interior / finite) (the tile's cut border draws proxies from the
//    interior: without it samp11 in 3 x 7 tiles kept 12 % too few). -error is global as it
//    is (a per-region bound).
//  - resample: lfs_min (default 2 x the median sample spacing: here the median over every
//    finite point's distance to its nearest other point, duplicates left out, found in a first
//    pass, phase 7, exact per point; pss_resample takes that median over a seeded subset of
//    4000 points) and lfs_max (default half the whole cloud's bounding-box diagonal); the
//    initial floaters: -initial x (loaded points / finite points), and so the sites of the
//    lfs field (max(2000, finite / 4) over the whole cloud).

/** The NaN-free points of a tile as a PCL cloud (every loaded point: interior and halo). */
void tileCloud(const std::vector<pss::tiles::TilePoint>& pts, pcl::PointCloud<pcl::PointXYZ>& c) {
  c.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) c[i].x = pts[i].x, c[i].y = pts[i].y, c[i].z = pts[i].z;
}

void tileCloud(const std::vector<pss::tiles::TilePoint>& pts, pcl::PointCloud<pcl::PointNormal>& c) {
  c.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pcl::PointNormal& p = c[i];
    p.x = pts[i].x, p.y = pts[i].y, p.z = pts[i].z;
    p.normal_x = pts[i].nx, p.normal_y = pts[i].ny, p.normal_z = pts[i].nz;
    p.curvature = 0.f;
  }
}

std::string reducePartPath(const std::string& dir, int tile) { return dir + "/reduced_" + std::to_string(tile) + ".bin"; }

/** A tile's share of a global count: count x loaded / finite, at least 1 and at most loaded. */
int tileShare(double count, std::size_t loaded, unsigned long long finite) {
  const double share = count * double(loaded) / double(std::max<unsigned long long>(finite, 1));
  return static_cast<int>(std::clamp<long>(std::lround(share), 1L, static_cast<long>(loaded)));
}

/** Keeps the outputs of \a out whose x, y lie in the column of \a tile and writes them to the
 *  tile's part file; \a reach(point) is the distance around a kept output that it depends on.
 *  Returns the halo the kept outputs would need; counts[0] = outputs kept, counts[1] = those
 *  whose reach is not all within the halo. */
template <typename OutT, typename Reach>
double keepOwned(const Plan& plan, const Task& task, const pcl::PointCloud<OutT>& out, Reach reach, TaskResult& res) {
  const pss::tiles::TileGrid grid = gridOf(plan);
  std::vector<OutT> kept;
  double needed = 0.0;
  for (const OutT& p : out) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    if (grid.tileOf(p.x, p.y) != task.tile) continue;
    kept.push_back(p);
    const double h = grid.haloFor(task.tile, p.x, p.y, reach(p));
    needed = std::max(needed, h);
    if (h > task.halo) ++res.counts[1];
  }
  res.counts[0] = static_cast<long long>(kept.size());
  writeFile(reducePartPath(plan.dir, task.tile), kept.data(), kept.size() * sizeof(OutT));
  return needed;
}

/** Whether a tile of this halo loads the whole cloud (its result then needs no wider one). */
bool loadsAll(const Plan& plan, const Task& task) {
  const pss::tiles::CloudSummary summary = summaryOf(plan);
  return gridOf(plan).coversAll(task.tile, task.halo, summary.lo, summary.hi);
}

template <typename PointT>
void reduceTile(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task,
                const std::vector<pss::tiles::TilePoint>& pts, TaskResult& res) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  tileCloud(pts, *cloud);
  pss::ProxyReductionOptions o = s.reduction;
  if (round.cell > 0.0) o.target_count = tileShare(round.cell, pts.size(), plan.finite);
  const auto reach = [](const pss::PointEllipsoid& p) { return 2.0 * double(p.a1); };
  for (int pass = 0;; ++pass) {
    pss::ProxyReduction<PointT> red;
    red.setInputCloud(cloud);
    red.setOptions(o);
    pcl::PointCloud<pss::PointEllipsoid> out;
    red.process(out);
    res.needed = keepOwned(plan, task, out, reach, res);
    if (pass > 0 || !(round.cell > 0.0)) break;
    // The tile's border draws proxies (the worst regions are where the cut surface ends), so
    // fewer than its share fall in the interior: once, the count is scaled to give the
    // interior its share of the global target (target x interior points / finite points).
    std::size_t interior = 0;
    for (const pss::tiles::TilePoint& p : pts) interior += p.interior ? 1 : 0;
    const double share = round.cell * double(interior) / double(std::max<unsigned long long>(plan.finite, 1));
    const double owned = static_cast<double>(res.counts[0]);
    if (std::abs(owned - share) <= std::max(1.0, 0.02 * share)) break;
    const double scaled = double(o.target_count) * share / std::max(owned, 0.5);
    const int next = static_cast<int>(std::clamp<double>(std::lround(scaled), 1.0, double(pts.size())));
    if (next == o.target_count) break;
    o.target_count = next;
    res.counts[0] = res.counts[1] = 0;
  }
}

template <typename PointT>
void resampleTile(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task,
                  const std::vector<pss::tiles::TilePoint>& pts, TaskResult& res) {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  tileCloud(pts, *cloud);
  pss::FloaterOptions o = s.floaters;
  o.threads = s.support.threads;
  o.lfs_min = round.min_radius;
  o.lfs_max = round.max_radius;
  o.initial_count = tileShare(s.floaters.initial_count, pts.size(), plan.finite);
  // The lfs sites: the whole run's count (-lfs_sites, else max(2000, finite / 4), as the
  // module picks it for the whole cloud), each tile its share by points: a tile would pick
  // at least 2000, which finds more of the sharp spots and so smaller lfs than the whole run.
  const double sites = s.floaters.lfs_sites > 0 ? double(s.floaters.lfs_sites)
                                                : std::max(2000.0, std::floor(double(plan.finite) / 4.0));
  o.lfs_sites = tileShare(sites, pts.size(), plan.finite);
  pss::FloaterResampling<PointT> fr;
  fr.setInputCloud(cloud);
  const pss::SupportSetup setup = s.support.setup<PointT>();
  if (setup.radius > 0.0)
    fr.setSearchRadius(setup.radius);
  else if (setup.k > 0)
    fr.setKSearch(setup.k);
  fr.setSurfaceOptions(s.support.surface);
  fr.setOptions(o);
  pcl::PointCloud<pss::PointRadius> out;
  fr.process(out);
  const double scale = o.support_scale;
  res.needed = keepOwned(plan, task, out, [scale](const pss::PointRadius& p) { return 3.0 * double(p.radius) / scale; }, res);
}

/** Phase 7: every interior point's distance to its nearest other loaded point (NaN for a
 *  duplicate), exact when the halo holds it; written in input order to spacingPath. */
void nearestSpacingTile(const Plan& plan, const Task& task, const std::vector<pss::tiles::TilePoint>& pts, TaskResult& res) {
  const pss::tiles::TileGrid grid = gridOf(plan);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  tileCloud(pts, *cloud);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setSortedResults(true);
  tree.setInputCloud(cloud);
  std::vector<double> d;
  std::vector<int> idx;
  std::vector<float> d2;
  double needed = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!pts[i].interior) continue;
    double best = std::numeric_limits<double>::infinity();
    if (tree.nearestKSearch((*cloud)[i], 2, idx, d2) == 2) {
      for (std::size_t m = 0; m < idx.size(); ++m) {
        if (static_cast<std::size_t>(idx[m]) == i) continue;
        const Eigen::Vector3d a(pts[i].x, pts[i].y, pts[i].z), b(pts[idx[m]].x, pts[idx[m]].y, pts[idx[m]].z);
        best = std::min(best, (a - b).norm());
      }
    }
    if (!std::isfinite(best)) {
      // A tile of one point: it needs the whole cloud.
      const pss::tiles::CloudSummary summary = summaryOf(plan);
      best = (summary.hi - summary.lo).norm();
    }
    needed = std::max(needed, grid.haloFor(task.tile, pts[i].x, pts[i].y, best));
    d.push_back(best > 0.0 ? best : std::numeric_limits<double>::quiet_NaN());
  }
  res.needed = needed;
  writeFile(spacingPath(plan.dir, task.tile), d.data(), d.size() * sizeof(double));
}

/** One task of reduce (phase 6) or resample (phases 7 and 8), on any rank. */
TaskResult runReduceTask(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task) {
  TaskResult res;
  try {
    if (const char* f = std::getenv("PSS_TILES_FAIL_TILE"); f && std::atoi(f) == task.tile)
      throw std::runtime_error("tile " + std::to_string(task.tile) + ": injected failure (PSS_TILES_FAIL_TILE)");
    if (const char* f = std::getenv("PSS_TILES_ABORT_RANK"); f && std::atoi(f) == g_rank) std::abort();
    const std::vector<pss::tiles::TilePoint> pts = pss::tiles::readTile(plan.dir, task.tile, plan.pieces);
    if (round.phase == 7)
      nearestSpacingTile(plan, task, pts, res);
    else if (round.phase == 6)
      plan.normals ? reduceTile<pcl::PointNormal>(s, plan, round, task, pts, res)
                   : reduceTile<pcl::PointXYZ>(s, plan, round, task, pts, res);
    else
      plan.normals ? resampleTile<pcl::PointNormal>(s, plan, round, task, pts, res)
                   : resampleTile<pcl::PointXYZ>(s, plan, round, task, pts, res);
    // A tile that is not exact in phase 7 is cut again; in phases 6 and 8 the halo is fixed
    // (outputs reaching beyond it are counted, not widened: the largest proxies and the
    // floaters of flat parts reach across the whole cloud).
    if (round.phase == 7 && res.needed > task.halo && !loadsAll(plan, task)) res.code = 1;
  } catch (const pcl::PCLException& e) {
    res.code = 2;
    std::snprintf(res.message, sizeof(res.message), "tile %d: %s", task.tile, pss::tools::messageOf(e).c_str());
  } catch (const std::exception& e) {
    res.code = 2;
    const std::string what = e.what();
    std::snprintf(res.message, sizeof(res.message), "%s%s", what.rfind("tile ", 0) == 0 ? "" : ("tile " + std::to_string(task.tile) + ": ").c_str(), what.c_str());
  }
  return res;
}

void printReduceHelp() {
  const pss::ProxyReductionOptions r;
  const pss::FloaterOptions f;
  print_info("\nSyntax is: [mpirun -np N] %s reduce input.{pcd,ply} output.{pcd,ply} [pss_reduce's options] [-tile S]\n", kTool);
  print_info("       or: [mpirun -np N] %s resample input.{pcd,ply} output.{pcd,ply} [pss_resample's options] [-tile S]\n", kTool);
  print_info(
      "  Per-tile pss_reduce (proxy ellipsoids) and pss_resample (floaters): every tile runs the\n"
      "  module on its interior and a halo and keeps the outputs whose position lies in its column;\n"
      "  the parts are merged by tile, then in the module's order. NOT byte for byte the untiled\n"
      "  output (both are global optimisations): it depends on the tile size, never on the rank\n"
      "  or thread count. Halos (-halo): 3 region radii of the target proxies; 3 floater spacings\n"
      "  at the lfs min(lfs_max, 4 lfs_min); outputs reaching beyond are counted. Global\n"
      "  parameters come from the whole cloud: the target count (each tile its share by points),\n"
      "  lfs_min (2 x the median nearest-neighbour spacing, a first pass) and lfs_max (half the\n"
      "  bounding-box diagonal). Refused: -labels, inputs with their own radius / ellipsoid fields.\n");
  print_info("  reduce's options (as pss_reduce): -target N | -ratio R (default ");
  print_value("%g", kTilesReduceRatio);
  print_info(") | -error E, -k (%d), -lambda (%g), -overlap (%g),\n", r.k, r.lambda, r.overlap);
  print_info("    -coverage (%d), -max_scale (%g), -eta (%g), -initial (%d), -growth (%g), -iterations (%d),\n", r.min_coverage,
             r.max_coverage_scale, r.normal_axis_ratio, r.initial_proxies, r.growth, r.max_iterations);
  print_info("    -teleport (%d), -rank_weight points|area, -seeding farthest|random, -seed (%llu), -threads\n", r.teleport,
             static_cast<unsigned long long>(r.seed));
  print_info("  resample's options (as pss_resample): -rho (%g), -initial (%d, the whole cloud's), -dt (%g),\n", f.rho,
             f.initial_count, f.dt);
  print_info("    -lipschitz (%g), -lfs_min, -lfs_max, -iterations (%d), -tolerance (%g), -energy_tolerance (%g),\n",
             f.lipschitz, f.max_iterations, f.tolerance, f.energy_tolerance);
  print_info("    -support_scale (%g), -seed (%llu), the input surface's -radius / -k (16) / -radius_scale / -normals /\n",
             f.support_scale, static_cast<unsigned long long>(f.seed));
  print_info("    -kernel / -eps / -no_off_center, -threads\n");
  print_info("    -halo H          = the tiles' halo (default: reduce 3 region radii of the global target,\n"
             "                       sqrt(area / (pi target)); resample 3 spacings at the lfs 4 lfs_min or lfs_max if smaller)\n");
  print_info("  and -ascii, and the tiling's -tile, -tmpdir, -chunk, -keep_tiles as above\n");
}

Settings parseReduceCommandLine(int argc, char** argv, bool& help) {
  using pss::tools::parseDouble;
  using pss::tools::parseIntAtLeast;
  using Text = const std::string&;
  Settings s;
  s.operation = argv[1];
  s.drop_failed = true;
  s.bias_correction = false;
  const bool reduce = s.operation == "reduce";
  pss::tools::OptionParser parser(kTool);
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.flag("-keep_tiles", [&] { s.keep = true; });
  parser.value("-tile", [&](Text a, Text v) { s.tile = pss::tools::parsePositive(a, v); });
  parser.value("-tmpdir", [&](Text, Text v) { s.tmpdir = v; });
  parser.value("-chunk", [&](Text a, Text v) { s.chunk = static_cast<std::size_t>(parseIntAtLeast(a, v, 1)); });
  parser.value("-halo", [&](Text a, Text v) { s.reduce_halo = pss::tools::parsePositive(a, v); });
  auto atLeast = [](Text a, Text v, double lo, bool strict, const char* says) {
    const double x = parseDouble(a, v);
    if (strict ? !(x > lo) : !(x >= lo)) throw UsageError("option " + a + ": " + v + " " + says);
    return x;
  };
  if (reduce) {
    pss::ProxyReductionOptions& o = s.reduction;
    parser.value("-target", [&](Text a, Text v) { s.reduce_target = parseIntAtLeast(a, v, 1); });
    parser.value("-ratio", [&](Text a, Text v) {
      s.reduce_ratio = parseDouble(a, v);
      if (!(s.reduce_ratio > 0.0 && s.reduce_ratio <= 1.0)) throw UsageError("option -ratio: " + v + " must be in (0, 1]");
    });
    parser.value("-error", [&](Text a, Text v) { o.target_error = pss::tools::parsePositive(a, v); });
    parser.value("-k", [&](Text a, Text v) { o.k = parseIntAtLeast(a, v, 3); });
    parser.value("-lambda", [&](Text a, Text v) { o.lambda = atLeast(a, v, 0.0, false, "must be >= 0"); });
    parser.value("-overlap", [&](Text a, Text v) { o.overlap = atLeast(a, v, 1.0, false, "must be >= 1"); });
    parser.value("-coverage", [&](Text a, Text v) { o.min_coverage = parseIntAtLeast(a, v, 0); });
    parser.value("-max_scale", [&](Text a, Text v) { o.max_coverage_scale = atLeast(a, v, 1.0, false, "must be >= 1"); });
    parser.value("-eta", [&](Text a, Text v) { o.normal_axis_ratio = pss::tools::parsePositive(a, v); });
    parser.value("-initial", [&](Text a, Text v) { o.initial_proxies = parseIntAtLeast(a, v, 1); });
    parser.value("-growth", [&](Text a, Text v) { o.growth = atLeast(a, v, 1.0, true, "must be above 1"); });
    parser.value("-iterations", [&](Text a, Text v) { o.max_iterations = parseIntAtLeast(a, v, 1); });
    parser.value("-teleport", [&](Text a, Text v) { o.teleport = parseIntAtLeast(a, v, 0); });
    parser.value("-rank_weight", [&](Text, Text v) {
      if (v == "points")
        o.rank_weight = pss::RankWeight::Points;
      else if (v == "area")
        o.rank_weight = pss::RankWeight::Area;
      else
        throw UsageError("option -rank_weight: unknown value '" + v + "' (points or area)");
    });
    parser.value("-seeding", [&](Text, Text v) {
      if (v == "farthest")
        o.seeding = pss::ProxySeeding::FarthestPoint;
      else if (v == "random")
        o.seeding = pss::ProxySeeding::Random;
      else
        throw UsageError("option -seeding: unknown value '" + v + "' (farthest or random)");
    });
    parser.value("-seed", [&](Text a, Text v) { o.seed = static_cast<std::uint64_t>(parseIntAtLeast(a, v, 0)); });
    parser.value("-threads", [&](Text a, Text v) { o.threads = parseIntAtLeast(a, v, 1); });
    parser.value("-labels", [&](Text, Text) -> void {
      throw UsageError("option -labels: the labels number the proxies of the whole run; pss_tiles reduce does not write them");
    });
  } else {
    s.support.select_scale = false;
    s.support.addTo(parser);
    pss::FloaterOptions& o = s.floaters;
    auto positive = [](Text a, Text v) { return pss::tools::parsePositive(a, v); };
    parser.value("-rho", [&](Text a, Text v) { o.rho = positive(a, v); });
    parser.value("-initial", [&](Text a, Text v) { o.initial_count = parseIntAtLeast(a, v, 1); });
    parser.value("-dt", [&](Text a, Text v) { o.dt = positive(a, v); });
    parser.value("-lipschitz", [&](Text a, Text v) {
      o.lipschitz = parseDouble(a, v);
      if (!(o.lipschitz > 0.0 && o.lipschitz <= 1.0)) throw UsageError("option -lipschitz: " + v + " must be in (0, 1]");
    });
    parser.value("-lfs_min", [&](Text a, Text v) { o.lfs_min = positive(a, v); });
    parser.value("-lfs_max", [&](Text a, Text v) { o.lfs_max = positive(a, v); });
    parser.value("-iterations", [&](Text a, Text v) { o.max_iterations = parseIntAtLeast(a, v, 1); });
    parser.value("-tolerance", [&](Text a, Text v) { o.tolerance = positive(a, v); });
    parser.value("-energy_tolerance", [&](Text a, Text v) { o.energy_tolerance = atLeast(a, v, 0.0, false, "must be >= 0"); });
    parser.value("-support_scale", [&](Text a, Text v) { o.support_scale = atLeast(a, v, 1.0, false, "must be >= 1"); });
    parser.value("-seed", [&](Text a, Text v) { o.seed = static_cast<std::uint64_t>(parseIntAtLeast(a, v, 0)); });
  }
  std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  files.erase(files.begin());  // the operation
  parser.requireInputAndOutput(files);
  if (reduce && s.reduce_target > 0 && s.reduce_ratio > 0.0) throw UsageError("options -target and -ratio exclude each other");
  if (!reduce) {
    s.support.check();
    const pss::FloaterOptions& o = s.floaters;
    if (o.lfs_min > 0.0 && o.lfs_max > 0.0 && o.lfs_max < o.lfs_min)
      throw UsageError("options -lfs_min and -lfs_max: " + pss::detail::formatNumber(o.lfs_min) + " is above " +
                       pss::detail::formatNumber(o.lfs_max));
  }
  s.input = files[0];
  s.output = files[1];
  pss::tools::requireCloudPaths({&s.input, &s.output});
  return s;
}

/** Rank 0: the parts of every tile in tile order into one cloud. */
template <typename OutT>
void mergeReduceParts(const std::string& dir, int tiles, pcl::PointCloud<OutT>& out) {
  out.clear();
  for (int t = 0; t < tiles; ++t) {
    const std::string path = reducePartPath(dir, t);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) continue;  // a tile without points of its own
    const std::size_t bytes = static_cast<std::size_t>(std::filesystem::file_size(path, ec));
    if (ec || bytes % sizeof(OutT) != 0) throw pss::IOError("'" + path + "' is truncated");
    std::vector<OutT> part(bytes / sizeof(OutT));
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    if (!f || (bytes > 0 && std::fread(part.data(), 1, bytes, f.get()) != bytes)) throw pss::IOError("cannot read '" + path + "'");
    for (const OutT& p : part) out.push_back(p);
    f.reset();
    std::remove(path.c_str());
  }
  out.width = static_cast<std::uint32_t>(out.size());
  out.height = 1;
  out.is_dense = true;
}

/** Rank 0, resample: the median nearest-neighbour spacing of every finite point from the
 *  phase 7 files (tile order), by selectFinite. */
double mergeSpacing(const std::string& dir, int tiles) {
  const std::string all = dir + "/spacing_all.bin";
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(all.c_str(), "wb"), &std::fclose);
  if (!out) throw pss::IOError("cannot write '" + all + "'");
  std::uint64_t finite = 0;
  for (int t = 0; t < tiles; ++t) {
    const std::string path = spacingPath(dir, t);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) continue;
    streamDoubles(path, [&](const double* v, std::size_t m) {
      for (std::size_t i = 0; i < m; ++i) finite += std::isfinite(v[i]) ? 1 : 0;
      if (std::fwrite(v, sizeof(double), m, out.get()) != m) throw pss::IOError("writing '" + all + "' failed (disk full?)");
    });
    std::remove(path.c_str());
  }
  if (std::fflush(out.get()) != 0) throw pss::IOError("writing '" + all + "' failed (disk full?)");
  out.reset();
  const double med = finite > 0 ? selectFinite(all, finite / 2) : 0.0;
  std::remove(all.c_str());
  return med;
}

/** A warning when the tiles are not much larger than their halo: each tile then owns only a
 *  few outputs, and rounding its share and its border's pull move the count and the quality
 *  (samp11 reduced in tiles of 23 m with a 17.5 m halo: +31 % proxies). */
void warnSmallTiles(const pss::tiles::TileGrid& grid, double halo) {
  if (grid.count() > 1 && grid.size < 2.0 * halo)
    print_warn("[%s] warning: tiles of edge %g are smaller than 2 halos (%g): the output count and its quality drift "
               "from the untiled run's; use larger tiles\n",
               kTool, grid.size, 2.0 * halo);
}

/** Rank 0's part of pss_tiles reduce and resample; returns the exit code. */
int runReduceRoot(const Settings& s, int ranks) {
  const bool reduce = s.operation == "reduce";
  pss::tools::checkOutputPath(s.output);
  raiseFileLimit();
  pcl::console::TicToc total;
  total.tic();
  std::unique_ptr<pss::io::CloudChunkReader> reader;
  {
    pss::tools::QuietPcl quiet(s.verbose);
    reader = std::make_unique<pss::io::CloudChunkReader>(s.input);
  }
  const pss::io::CloudFields fields = pss::io::describeFields(reader->layout());
  print_info("Reading input ");
  print_value("%s ", s.input.c_str());
  print_info("[");
  print_value("%llu", static_cast<unsigned long long>(reader->size()));
  print_info(" points, %s]\n", reader->chunked() ? "in chunks" : "read whole (binary_compressed PCD / PLY)");
  if (reader->size() == 0) throw pss::InvalidInputError("input cloud '" + s.input + "' is empty");
  if (!fields.has_xyz) throw pss::InvalidInputError("'" + s.input + "' has no x y z fields (it has: " + fields.list() + ")");
  if (fields.has_radius || fields.has_ellipsoid)
    throw pss::InvalidInputError("'" + s.input + "' has its own radius or ellipsoid supports, which pss_tiles " + s.operation +
                                 " does not tile");
  if (!reduce) s.support.checkNormals(fields, s.input);
  pcl::console::TicToc summary_time;
  summary_time.tic();
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(*reader, s.chunk);
  g_times.summary = summary_time.toc() / 1000.0;
  if (summary.finite == 0)
    throw pss::InvalidInputError("'" + s.input + "' has no finite point (all " + std::to_string(summary.points) +
                                 " points are NaN or Inf)");
  // The global target count (pss_reduce's rule, from the whole cloud's finite points).
  double target = 0.0;
  if (reduce) {
    if (s.reduce_target > 0) {
      if (static_cast<std::uint64_t>(s.reduce_target) > summary.finite)
        throw pss::InvalidInputError("option -target: " + std::to_string(s.reduce_target) + " is above the " +
                                     std::to_string(summary.finite) + " finite points of '" + s.input + "'");
      target = s.reduce_target;
    } else if (s.reduce_ratio > 0.0 || s.reduction.target_error == 0.0) {
      const double r = s.reduce_ratio > 0.0 ? s.reduce_ratio : kTilesReduceRatio;
      target = std::max(1.0, double(std::lround(r * double(summary.finite))));
    }
  }

  Plan plan;
  plan.normals = summary.normal_fields ? 1 : 0;  // the point type pss_reduce / pss_resample pick
  for (int d = 0; d < 3; ++d) plan.lo[d] = summary.lo(d), plan.hi[d] = summary.hi(d), plan.first[d] = summary.first(d);
  plan.finite = summary.finite;
  const Eigen::Vector3d ext = summary.hi - summary.lo;
  const double area = std::max(ext.x() * ext.y(), 1e-300);
  double size = s.tile;
  const double tile_target = std::max(2e4, std::min(double(s.tile_points), double(summary.finite) / (8.0 * ranks)));
  if (!(size > 0.0)) size = std::max(std::sqrt(area * tile_target / double(summary.finite)), 1e-9 + 1e-6 * ext.maxCoeff());
  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, size);
  plan.x0 = grid.x0, plan.y0 = grid.y0, plan.size = grid.size, plan.nx = grid.nx, plan.ny = grid.ny;
  plan.points = summary.points;
  plan.pieces = ranks > 1 && reader->chunked() && reader->seekable() && double(grid.count()) * ranks < double(1 << 24)
                    ? ranks
                    : 1;
  const std::string parent = !s.tmpdir.empty() ? s.tmpdir
                             : std::filesystem::path(s.output).has_parent_path()
                                 ? std::filesystem::path(s.output).parent_path().string()
                                 : std::string(".");
  pss::tiles::TemporaryDirectory dir(parent);
  if (s.keep) dir.keep();
  std::snprintf(plan.dir, sizeof(plan.dir), "%s", dir.path().c_str());
  if (!s.keep) {
    std::snprintf(g_tmpdir, sizeof(g_tmpdir), "%s", dir.path().c_str());
    std::signal(SIGTERM, removeTilesAndExit);
    std::signal(SIGINT, removeTilesAndExit);
  }
  plan.ok = 1;
  bcastQuietly(&plan, sizeof(plan));
  g_stage = 1;
  print_info("Tiles: ");
  print_value("%d x %d", grid.nx, grid.ny);
  print_info(" of edge ");
  print_value("%g", grid.size);
  print_info(", %d rank%s, temporary directory ", ranks, ranks == 1 ? "" : "s");
  print_value("%s\n", dir.path().c_str());

  pss::tiles::BucketOptions bucket;
  bucket.chunk = s.chunk;
  bucket.normals = summary.normal_fields;
  std::vector<TaskResult> per_tile(static_cast<std::size_t>(grid.count()));
  std::vector<std::uint64_t> piece_interior;
  const double spacing = std::sqrt(area / double(summary.finite));  // of a 2.5-d cloud
  RoundHeader round;
  std::size_t kept = 0;
  if (reduce) {
    round.phase = 6;
    round.cell = target;
    const double proxies = target > 0.0 ? target : std::max(1.0, kTilesReduceRatio * double(summary.finite));
    const double region = std::sqrt(area / (M_PI * proxies));
    print_info("Reducing to ");
    print_value("%g", target);
    const double halo = s.reduce_halo > 0.0 ? s.reduce_halo : 3.0 * region;
    print_info(" proxies over the whole cloud (each tile its share by points), halo ");
    print_value("%g\n", halo);
    warnSmallTiles(grid, halo);
    std::vector<pss::tiles::TileRequest> first;
    for (int t = 0; t < grid.count(); ++t) first.push_back({t, halo});
    runPhase(s, plan, round, *reader, first, bucket, ranks, per_tile, piece_interior);
    pcl::PointCloud<pss::PointEllipsoid> out;
    mergeReduceParts(dir.path(), grid.count(), out);
    if (out.empty()) throw pss::InvalidInputError("'" + s.input + "': no tile kept a proxy");
    pcl::console::TicToc tt;
    tt.tic();
    {
      pss::tools::QuietPcl quiet(s.verbose);
      pss::io::saveCloud(s.output, out, !s.ascii);
    }
    g_times.output = tt.toc() / 1000.0;
    kept = out.size();
  } else {
    // Phase 7: the median nearest-neighbour spacing of the whole cloud (lfs_min's default).
    double lfs_min = s.floaters.lfs_min, lfs_max = s.floaters.lfs_max;
    if (!(lfs_min > 0.0)) {
      round.phase = 7;
      std::vector<pss::tiles::TileRequest> first;
      for (int t = 0; t < grid.count(); ++t) first.push_back({t, 3.0 * spacing});
      runPhase(s, plan, round, *reader, first, bucket, ranks, per_tile, piece_interior);
      const double med = mergeSpacing(dir.path(), grid.count());
      if (!(med > 0.0)) throw pss::InvalidInputError("'" + s.input + "': every point is a duplicate (no sample spacing)");
      lfs_min = 2.0 * med;
    }
    if (!(lfs_max > 0.0)) lfs_max = std::max(lfs_min, 0.5 * ext.norm());
    print_info("Resampling with lfs in [");
    print_value("%g", lfs_min);
    print_info(", ");
    print_value("%g", lfs_max);
    const double halo = s.reduce_halo > 0.0 ? s.reduce_halo : 3.0 * s.floaters.rho * std::min(lfs_max, 4.0 * lfs_min);
    print_info("] (the whole cloud's), rho ");
    print_value("%g", s.floaters.rho);
    print_info(", halo ");
    print_value("%g\n", halo);
    warnSmallTiles(grid, halo);
    round = RoundHeader();
    round.phase = 8;
    round.min_radius = lfs_min;
    round.max_radius = lfs_max;
    std::vector<pss::tiles::TileRequest> first;
    for (int t = 0; t < grid.count(); ++t) first.push_back({t, halo});
    runPhase(s, plan, round, *reader, first, bucket, ranks, per_tile, piece_interior);
    pcl::PointCloud<pss::PointRadius> out;
    mergeReduceParts(dir.path(), grid.count(), out);
    if (out.empty()) throw pss::InvalidInputError("'" + s.input + "': no tile kept a floater");
    pcl::console::TicToc tt;
    tt.tic();
    {
      pss::tools::QuietPcl quiet(s.verbose);
      pss::io::saveCloud(s.output, out, !s.ascii);
    }
    g_times.output = tt.toc() / 1000.0;
    kept = out.size();
  }
  print_info(reduce ? "Reduced " : "Resampled ");
  print_value("%llu", static_cast<unsigned long long>(summary.finite));
  print_info(" points to ");
  print_value("%zu", kept);
  print_info(reduce ? " proxies" : " samples");
  print_info(" (by tile, then the module's order) into ");
  print_value("%s", s.output.c_str());
  long long beyond = 0;
  for (const TaskResult& r : per_tile) beyond += r.counts[1];
  print_info("; ");
  print_value("%lld", beyond);
  print_info(reduce ? " proxies reach (2 a1) beyond their tile's halo\n" : " floaters reach (3 spacings) beyond their tile's halo\n");
  return finishRoot(ranks, total.toc() / 1000.0, nullptr);
}
