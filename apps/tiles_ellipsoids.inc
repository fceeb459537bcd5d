// pss_tiles ellipsoids: tiled pss_ellipsoids (issue 16). A fragment of pss_tiles.cpp, included
// inside its anonymous namespace before runRoot: it uses the tool's rounds, cuts and merges.
//
// Phase 1: per point d_k and the whole cloud's rank of its k-th neighbour
// (pss::tiles::knnRanksOfTile), merged in input order into radii.bin and ranks.bin.
// Phase 4: the ellipsoids (pss::tiles::ellipsoidsOfTile) on tiles cut with support halos of
// those radii, each rank reading the ranks of its tile's points from ranks.bin. The records
// are merged in input order by writeOutput (non-finite points left out, as pss_ellipsoids).

/** pss_ellipsoids' -sectors default (kDefaultSectors of apps/pss_ellipsoids.cpp). */
constexpr int kEllipsoidSectors = 8;

/** The merge record of phase 1, per interior point. */
struct KnnRankRecord {
  double kth = 0.0;
  pss::tiles::NeighborRank last;
};

std::string ranksPath(const std::string& dir) { return dir + "/ranks.bin"; }

void printEllipsoidsHelp() {
  pss::CovarianceEllipsoidOptions d;
  d.sectors = kEllipsoidSectors;
  print_info("\nSyntax is: [mpirun -np N] %s ellipsoids input.{pcd,ply} output.{pcd,ply} [options]\n", kTool);
  print_info(
      "  Tiled, out-of-core pss_ellipsoids: the output is byte for byte that of pss_ellipsoids with\n"
      "  the same options, for any tile size and rank count. Two passes: the k-th neighbour of every\n"
      "  point (halo checked per point against its distance), then the ellipsoids on tiles whose\n"
      "  halos hold every point whose k nearest can reach the tile (the symmetrised sets), each\n"
      "  tile's halo checked per point. Normals are oriented by the input normals (every point has a\n"
      "  finite, non-zero one) or not at all (-no_orient); MST propagation is global: refused.\n");
  print_info("  where options are pss_ellipsoids':\n");
  print_info("    -k K             = neighbours per point, K >= 3 (default: ");
  print_value("%d", 16);
  print_info(")\n    -eta E           = normal half-axis >= E x a2, E >= 0 (default: ");
  print_value("%g", d.normal_axis_ratio);
  print_info(")\n    -sagitta C       = normal half-axis >= C x sagitta of the tangential ellipse, C >= 0 (default: ");
  print_value("%g", d.sagitta_factor);
  print_info(")\n    -sphere_ratio Q  = a2/a1 >= Q gives a sphere of radius a1, Q >= 0 (default: ");
  print_value("%g", d.sphere_ratio);
  print_info(")\n    -scale S         = global overlap scale of every half-axis, S > 0 (default: ");
  print_value("%g", d.scale);
  print_info(")\n    -coverage F      = enlarge until at least F of the neighbours are inside, 0 <= F <= 1 (default: ");
  print_value("%g", d.min_coverage);
  print_info(")\n    -sectors S       = nearest neighbours in each of S tangent sectors, S >= 3; 0 = all (default: ");
  print_value("%d", d.sectors);
  print_info(")\n    -sector_count C  = neighbours kept per sector, C >= 1 (default: ");
  print_value("%d", d.sector_count);
  print_info(")\n    -no_symmetrize   = use the plain kNN lists (default: symmetrised)\n");
  print_info("    -no_orient       = without input normals, leave the normal signs arbitrary (needed here)\n");
  print_info("    -threads N, -ascii, and the tiling's -tile, -tmpdir, -chunk, -keep_tiles as above\n");
}

Settings parseEllipsoidsCommandLine(int argc, char** argv, bool& help) {
  using pss::tools::parseDouble;
  Settings s;
  s.operation = "ellipsoids";
  s.drop_failed = true;  // the non-finite points are left out (pss_ellipsoids); every record is kept
  s.bias_correction = false;
  pss::CovarianceEllipsoidOptions& o = s.ellipsoid_options;
  o.sectors = kEllipsoidSectors;
  pss::tools::OptionParser parser(kTool);
  parser.flag("-no_symmetrize", [&] { o.symmetrize = false; });
  parser.flag("-no_orient", [&] { o.orient = false; });
  parser.flag("-ascii", [&] { s.ascii = true; });
  parser.flag("-v", [&] { s.verbose = true; });
  parser.flag("-keep_tiles", [&] { s.keep = true; });
  auto nonNegative = [](const std::string& a, const std::string& v) {
    const double x = parseDouble(a, v);
    if (!(x >= 0.0)) throw UsageError("option " + a + ": " + v + " must be >= 0");
    return x;
  };
  parser.value("-k", [&](const std::string& a, const std::string& v) { s.ellipsoid_k = pss::tools::parseIntAtLeast(a, v, 3); });
  parser.value("-eta", [&](const std::string& a, const std::string& v) { o.normal_axis_ratio = nonNegative(a, v); });
  parser.value("-sagitta", [&](const std::string& a, const std::string& v) { o.sagitta_factor = nonNegative(a, v); });
  parser.value("-sphere_ratio", [&](const std::string& a, const std::string& v) { o.sphere_ratio = nonNegative(a, v); });
  parser.value("-scale", [&](const std::string& a, const std::string& v) { o.scale = pss::tools::parsePositive(a, v); });
  parser.value("-coverage", [&](const std::string& a, const std::string& v) {
    o.min_coverage = nonNegative(a, v);
    if (o.min_coverage > 1.0) throw UsageError("option -coverage: " + v + " must be at most 1");
  });
  parser.value("-threads", [&](const std::string& a, const std::string& v) { o.threads = pss::tools::parseIntAtLeast(a, v, 1); });
  parser.value("-sectors", [&](const std::string& a, const std::string& v) {
    o.sectors = pss::tools::parseInt(a, v);
    if (o.sectors < 0 || o.sectors == 1 || o.sectors == 2) throw UsageError("option -sectors: " + v + " must be 0 or at least 3");
  });
  parser.value("-sector_count", [&](const std::string& a, const std::string& v) {
    o.sector_count = pss::tools::parseIntAtLeast(a, v, 1);
  });
  parser.value("-tile", [&](const std::string& a, const std::string& v) { s.tile = pss::tools::parsePositive(a, v); });
  parser.value("-tmpdir", [&](const std::string&, const std::string& v) { s.tmpdir = v; });
  parser.value("-chunk", [&](const std::string& a, const std::string& v) {
    s.chunk = static_cast<std::size_t>(pss::tools::parseIntAtLeast(a, v, 1));
  });
  std::vector<std::string> files = parser.parse(argc, argv, help);
  if (help) return s;
  files.erase(files.begin());  // the operation
  parser.requireInputAndOutput(files);
  s.input = files[0];
  s.output = files[1];
  pss::tools::requireCloudPaths({&s.input, &s.output});
  return s;
}

/** The records of pss_ellipsoids' output (pss::PointEllipsoid, packed). */
OutputRecord ellipsoidOutputRecord() {
  OutputRecord o;
  pcl::PointCloud<pss::PointEllipsoid> nan_point(1, 1);
  pss::PointEllipsoid& q = nan_point[0];
  q.x = q.y = q.z = q.normal_x = q.normal_y = q.normal_z = std::numeric_limits<float>::quiet_NaN();
  q.t1_x = q.t1_y = q.t1_z = q.t2_x = q.t2_y = q.t2_z = q.a1 = q.a2 = q.a3 = std::numeric_limits<float>::quiet_NaN();
  pss::io::toPackedCloud2(nan_point, o.layout);
  o.nan_record = o.layout.data;
  o.step = o.layout.point_step;
  o.layout.data.clear();
  return o;
}

/** The ranks of the k-th neighbours of \a pts (input order) from ranks.bin: one read per run
 *  of consecutive input indices. */
std::vector<pss::tiles::NeighborRank> readRanks(const std::string& dir, const std::vector<pss::tiles::TilePoint>& pts) {
  const std::string path = ranksPath(dir);
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw pss::IOError("cannot read '" + path + "'");
  std::vector<pss::tiles::NeighborRank> out(pts.size());
  bool ok = true;
  for (std::size_t a = 0; a < pts.size() && ok;) {
    std::size_t b = a + 1;
    while (b < pts.size() && pts[b].index == pts[b - 1].index + 1) ++b;
    const std::size_t bytes = (b - a) * sizeof(pss::tiles::NeighborRank);
    char* dst = reinterpret_cast<char*>(out.data() + a);
    off_t at = static_cast<off_t>(pts[a].index * sizeof(pss::tiles::NeighborRank));
    for (std::size_t done = 0; ok && done < bytes;) {
      const ssize_t r = ::pread(fd, dst + done, bytes - done, at);
      if (r <= 0) ok = false;
      else done += static_cast<std::size_t>(r), at += r;
    }
    a = b;
  }
  ::close(fd);
  if (!ok) throw pss::IOError("'" + path + "' is truncated");
  return out;
}

/** One task of the ellipsoids' rounds (phase 1: the k-th neighbours, 5: the ellipsoids; in
 *  phase 5 round.pad = 1: orient by the input normals), on any rank. Phase 1 reports in
 *  counts[0] the interior points without a usable normal, phase 5 the points by
 *  pss::EllipsoidStatus; `needed` is the halo the tile needed. */
TaskResult runEllipsoidsTask(const Settings& s, const Plan& plan, const RoundHeader& round, const Task& task) {
  TaskResult res;
  try {
    // Fault injection for the tests, as pss_tiles project.
    if (const char* f = std::getenv("PSS_TILES_FAIL_TILE"); f && std::atoi(f) == task.tile)
      throw std::runtime_error("tile " + std::to_string(task.tile) + ": injected failure (PSS_TILES_FAIL_TILE)");
    if (const char* f = std::getenv("PSS_TILES_ABORT_RANK"); f && std::atoi(f) == g_rank) std::abort();
    const pss::tiles::TileGrid grid = gridOf(plan);
    const pss::tiles::CloudSummary summary = summaryOf(plan);
    const std::vector<pss::tiles::TilePoint> pts = pss::tiles::readTile(plan.dir, task.tile, plan.pieces);
    if (round.phase == 1) {
      const pss::tiles::TileKnnRanks r = pss::tiles::knnRanksOfTile(pts, grid, task.tile, task.halo, s.ellipsoid_k, summary,
                                                                    s.ellipsoid_options.threads);
      res.needed = r.needed_halo;
      if (r.needed_halo > task.halo) {
        res.code = 1;
        return res;
      }
      std::vector<KnnRankRecord> rec(r.index.size());
      for (std::size_t a = 0; a < rec.size(); ++a) rec[a].kth = r.kth[a], rec[a].last = r.last[a];
      writeFile(knnPath(plan.dir, task.tile), rec.data(), rec.size() * sizeof(KnnRankRecord));
      // The estimation orients by the input normals when every one is finite and non-zero.
      for (const pss::tiles::TilePoint& p : pts) {
        const Eigen::Vector3d v(p.nx, p.ny, p.nz);
        if (p.interior && !(v.allFinite() && v.squaredNorm() > 0.0)) ++res.counts[0];
      }
      return res;
    }
    const std::vector<pss::tiles::NeighborRank> ranks = readRanks(plan.dir, pts);
    pss::tiles::TileEllipsoidSettings ts;
    ts.k = s.ellipsoid_k;
    ts.options = s.ellipsoid_options;
    ts.reference_normals = round.pad != 0;
    const pss::tiles::TileEllipsoids r = pss::tiles::ellipsoidsOfTile(pts, ranks, grid, task.tile, task.halo, ts, summary);
    res.needed = r.needed_halo;
    if (r.needed_halo > task.halo) {
      res.code = 1;
      return res;
    }
    pcl::PointCloud<pss::PointEllipsoid> cloud;
    cloud.resize(r.points.size());
    for (std::size_t i = 0; i < r.points.size(); ++i) cloud[i] = r.points[i];
    pcl::PCLPointCloud2 blob;
    pss::io::toPackedCloud2(cloud, blob);
    // The part: per point a status byte (0: kept) and its record.
    std::vector<std::uint8_t> part(r.points.size() * (1 + blob.point_step), 0);
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      std::memcpy(&part[i * (1 + blob.point_step) + 1], &blob.data[i * blob.point_step], blob.point_step);
      ++res.counts[std::min<int>(kStatusCount - 1, static_cast<int>(r.status[i]))];
    }
    writeFile(partPath(plan.dir, task.tile), part.data(), part.size());
  } catch (const pcl::PCLException& e) {
    res.code = 2;
    std::snprintf(res.message, sizeof(res.message), "%s", pss::tools::messageOf(e).c_str());
  } catch (const std::exception& e) {
    res.code = 2;
    std::snprintf(res.message, sizeof(res.message), "%s", e.what());
  }
  return res;
}

/** Rank 0, after phase 1: d_k of every point in input order into radii.bin (NaN: no owner)
 *  and the rank of its k-th neighbour into ranks.bin (zero: no owner). */
void mergeKnnRanks(const std::string& dir, int tiles, int pieces, const pss::tiles::CloudSummary& summary) {
  const std::string radii_path = dir + "/radii.bin", ranks_path = ranksPath(dir);
  PartReaders knn(tiles, [&](int t) { return knnPath(dir, t); });
  OwnerReader owners(dir, pieces);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> radii(std::fopen(radii_path.c_str(), "wb"), &std::fclose);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> ranks(std::fopen(ranks_path.c_str(), "wb"), &std::fclose);
  if (!radii || !ranks) throw pss::IOError("cannot write '" + radii_path + "' or '" + ranks_path + "'");
  std::vector<std::uint32_t> own(1 << 16);
  std::vector<double> r;
  std::vector<pss::tiles::NeighborRank> q;
  for (std::uint64_t done = 0; done < summary.points;) {
    const std::size_t m = static_cast<std::size_t>(std::min<std::uint64_t>(own.size(), summary.points - done));
    owners.read(own.data(), m);
    r.assign(m, std::numeric_limits<double>::quiet_NaN());
    q.assign(m, pss::tiles::NeighborRank());
    for (std::size_t i = 0; i < m; ++i) {
      if (own[i] == pss::tiles::kNoTile) continue;
      KnnRankRecord rec;
      knn.read(static_cast<int>(own[i]), &rec, sizeof rec);
      r[i] = rec.kth;
      q[i] = rec.last;
    }
    if (std::fwrite(r.data(), sizeof(double), m, radii.get()) != m ||
        std::fwrite(q.data(), sizeof(pss::tiles::NeighborRank), m, ranks.get()) != m)
      throw pss::IOError("writing '" + radii_path + "' failed (disk full?)");
    done += m;
  }
  if (std::fflush(radii.get()) != 0 || std::fflush(ranks.get()) != 0)
    throw pss::IOError("writing '" + radii_path + "' failed (disk full?)");
  for (int t = 0; t < tiles; ++t) std::remove(knnPath(dir, t).c_str());
}

/** Rank 0's part of pss_tiles ellipsoids; returns the exit code. */
int runEllipsoidsRoot(const Settings& s, int ranks) {
  pss::tools::checkOutputPath(s.output);
  raiseFileLimit();
  const pss::CovarianceEllipsoidOptions& o = s.ellipsoid_options;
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
  print_info("Available dimensions: ");
  print_value("%s\n", fields.list().c_str());
  if (reader->size() == 0) throw pss::InvalidInputError("input cloud '" + s.input + "' is empty");
  if (!fields.has_xyz) throw pss::InvalidInputError("'" + s.input + "' has no x y z fields (it has: " + fields.list() + ")");
  const std::string refuse_mst =
      "orienting the normals by MST propagation walks the whole cloud, which tiles cannot reproduce: give input normals "
      "(finite and non-zero on every point) or pass -no_orient";
  if (o.orient && !fields.has_normals) throw pss::InvalidInputError("'" + s.input + "' has no normals: " + refuse_mst);
  pcl::console::TicToc summary_time;
  summary_time.tic();
  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(*reader, s.chunk);
  g_times.summary = summary_time.toc() / 1000.0;
  if (summary.finite == 0) throw pss::InvalidInputError("'" + s.input + "' has no finite point");
  if (static_cast<std::uint64_t>(s.ellipsoid_k) >= summary.finite)
    throw pss::InvalidInputError("option -k: " + std::to_string(s.ellipsoid_k) + " needs more than " +
                                 std::to_string(s.ellipsoid_k) + " finite points, '" + s.input + "' has " +
                                 std::to_string(summary.finite));

  Plan plan;
  for (int d = 0; d < 3; ++d) plan.lo[d] = summary.lo(d), plan.hi[d] = summary.hi(d);
  const Eigen::Vector3d ext = summary.hi - summary.lo;
  const double area = std::max(ext.x() * ext.y(), 1e-300);
  const double spacing = std::sqrt(area / double(summary.finite));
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
  print_info(", %d rank%s", ranks, ranks == 1 ? "" : "s");
  if (plan.pieces > 1) print_info(" (each cuts and writes its range of the input)");
  print_info(", temporary directory ");
  print_value("%s\n", dir.path().c_str());

  pss::tiles::BucketOptions bucket;
  bucket.chunk = s.chunk;
  bucket.normals = summary.normal_fields;
  std::vector<TaskResult> knn_tiles(static_cast<std::size_t>(grid.count()));
  std::vector<std::uint64_t> piece_interior;
  // Phase 1: the k-th neighbours; halo first guess 2 x the k-th distance of a uniform disc.
  RoundHeader round;
  round.phase = 1;
  {
    std::vector<pss::tiles::TileRequest> first;
    const double guess = 2.0 * spacing * std::sqrt(double(s.ellipsoid_k) / M_PI);
    for (int t = 0; t < grid.count(); ++t) first.push_back({t, guess});
    runPhase(s, plan, round, *reader, first, bucket, ranks, knn_tiles, piece_interior);
  }
  long long unusable = 0;
  for (const TaskResult& r : knn_tiles) unusable += r.counts[0];
  const bool by_normals = fields.has_normals && unusable == 0;
  if (o.orient && !by_normals)
    throw pss::InvalidInputError("'" + s.input + "': " + std::to_string(unusable) + " points have no usable normal: " +
                                 refuse_mst);
  pcl::console::TicToc radii_time;
  radii_time.tic();
  mergeKnnRanks(dir.path(), grid.count(), plan.pieces, summary);
  g_times.radii = radii_time.toc() / 1000.0;
  // Phase 5: the ellipsoids, support halos of d_k; first halo the one phase 1 needed (the
  // same check on kNN(i)).
  round = RoundHeader();
  round.phase = 5;
  round.pad = by_normals ? 1 : 0;
  bucket.support_halo = true;
  bucket.radius = 0.0;
  bucket.margin = 0.0;
  bucket.radii_path = dir.path() + "/radii.bin";
  std::vector<TaskResult> per_tile(static_cast<std::size_t>(grid.count()));
  {
    std::vector<pss::tiles::TileRequest> first;
    for (int t = 0; t < grid.count(); ++t) first.push_back({t, knn_tiles[t].needed});
    runPhase(s, plan, round, *reader, first, bucket, ranks, per_tile, piece_interior);
  }
  long long by_status[3] = {0, 0, 0};
  for (const TaskResult& r : per_tile)
    for (int k = 0; k < 3; ++k) by_status[k] += r.counts[k];
  const long long n = static_cast<long long>(summary.finite);
  print_info("Estimated ");
  print_value("%lld", n);
  print_info(" ellipsoids in %g ms: ", total.toc());
  print_value("%lld", by_status[0]);
  print_info(" anisotropic, ");
  print_value("%lld", by_status[1]);
  print_info(" spheres, ");
  print_value("%lld", by_status[2]);
  print_info(" degenerate (NaN); normals oriented by %s\n", by_normals ? "the input normals" : "nothing");
  if (by_status[2] == n)
    throw pss::InvalidInputError("'" + s.input + "': every neighbourhood is collinear or degenerate (raise -k)");
  if (summary.points > summary.finite) {
    print_info("Skipped ");
    print_value("%llu", static_cast<unsigned long long>(summary.points - summary.finite));
    print_info(" input points with non-finite coordinates\n");
  }
  writeOutput(s, plan, fields, piece_interior, summary.finite);
  return finishRoot(ranks, total.toc() / 1000.0, "k-th neighbour ranks");
}
