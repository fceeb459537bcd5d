// pss_tiles project with radii chosen from the data (pss_project's default, issue 16). A
// fragment of pss_tiles.cpp, included inside its anonymous namespace: it uses the tool's
// rounds, cuts and merges.
//
// Phase 9: per tile, the radii of pss::selectScales of its interior points
// (pss::tiles::scalesOfTile, halos checked per point, cut again where they need more), written
// as the k-th distances of phase 1 are; mergeRadii then gives the zero radii of duplicated
// points the median of all positive radii (radix selection over radii.bin), as selectScales.
// Phase 2, the projection, is the one of -k.

/** The selection's options as pss_project's PSSProjection sets them: the kernel from the
 *  surface's, gamma kCorrectedResidualBias when it corrects the bias (automatic gamma). */
pss::ScaleSelectionOptions scaleOptions(const Settings& s) {
  pss::ScaleSelectionOptions o = s.support.support.scale;
  o.kernel = s.support.surface.kernel;
  if (o.residual_bias == 0.0 && s.bias_correction) o.residual_bias = pss::kCorrectedResidualBias;
  return o;
}

/** Phase 9 on one tile: its interior radii, or res.code 1 with the halo they need. */
std::vector<double> tileScales(const Settings& s, const std::vector<pss::tiles::TilePoint>& pts,
                               const pss::tiles::TileGrid& grid, const Task& task, const pss::tiles::CloudSummary& summary,
                               TaskResult& res) {
  const pss::tiles::TileScales r =
      pss::tiles::scalesOfTile(pts, grid, task.tile, task.halo, scaleOptions(s), summary, s.support.threads);
  if (r.needed_halo > task.halo) {
    res.code = 1;
    res.needed = r.needed_halo;
    return {};
  }
  return r.radii;
}
