// Explicit instantiations of the meshing adapter (skipped under PSS_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <pss/common/point_types.h>
#include <pss/surface/pss_reconstruction.h>
#include <pss/surface/impl/pss_reconstruction.hpp>

#include <pcl/impl/pcl_base.hpp>
#include <pcl/surface/impl/reconstruction.hpp>

#ifndef PSS_NO_PRECOMPILE
// pcl::PCLBase<pss::PointRadius / PointEllipsoid> are instantiated in pss_projection.cpp.
template class pss::PSSReconstruction<pcl::PointXYZ>;
template class pss::PSSReconstruction<pcl::PointNormal>;
template class pss::PSSReconstruction<pcl::PointXYZRGBNormal>;
template class pss::PSSReconstruction<pss::PointRadius>;
template class pss::PSSReconstruction<pss::PointEllipsoid>;
#endif
