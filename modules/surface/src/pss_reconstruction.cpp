// Explicit instantiations of the meshing adapter (skipped under PSS_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <pss/common/point_types.h>
#include <pss/surface/pss_reconstruction.h>
#include <pss/surface/impl/pss_reconstruction.hpp>

#include <pcl/impl/pcl_base.hpp>
#include <pcl/kdtree/impl/kdtree_flann.hpp>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/search/impl/organized.hpp>
#include <pcl/search/impl/search.hpp>
#include <pcl/surface/impl/reconstruction.hpp>

#ifndef PSS_NO_PRECOMPILE
// pcl::PCLBase<pss::PointRadius / PointEllipsoid> are instantiated in pss_projection.cpp. PCL's
// library has no SurfaceReconstruction (nor search classes) for our point types; the header
// declares these extern, so users need no PCL template bodies.
template class pcl::SurfaceReconstruction<pss::PointRadius>;
template class pcl::SurfaceReconstruction<pss::PointEllipsoid>;
template class pss::PSSReconstruction<pcl::PointXYZ>;
template class pss::PSSReconstruction<pcl::PointNormal>;
template class pss::PSSReconstruction<pcl::PointXYZRGBNormal>;
template class pss::PSSReconstruction<pss::PointRadius>;
template class pss::PSSReconstruction<pss::PointEllipsoid>;
#endif
