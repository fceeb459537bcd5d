// Explicit instantiations of the projection adapter (skipped under PSS_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <pss/common/point_types.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/impl/pss_projection.hpp>

#include <pcl/impl/pcl_base.hpp>

#ifndef PSS_NO_PRECOMPILE
template class pcl::PCLBase<pss::PointRadius>;
template class pcl::PCLBase<pss::PointEllipsoid>;
template class pss::PSSProjection<pcl::PointXYZ>;
template class pss::PSSProjection<pcl::PointXYZI>;
template class pss::PSSProjection<pcl::PointXYZRGB>;
template class pss::PSSProjection<pcl::PointNormal>;
template class pss::PSSProjection<pss::PointRadius>;
template class pss::PSSProjection<pss::PointEllipsoid>;
#endif
