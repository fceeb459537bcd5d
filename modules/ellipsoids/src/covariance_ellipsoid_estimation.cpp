// Explicit instantiations of the ellipsoid estimation adapter (skipped under PSS_NO_PRECOMPILE).
// pcl::Feature<PointInT, pss::PointEllipsoid> is not precompiled by PCL: its bodies are needed.
#define PCL_NO_PRECOMPILE
#include <pss/common/point_types.h>
#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/ellipsoids/impl/covariance_ellipsoid_estimation.hpp>

#include <pcl/features/impl/feature.hpp>
#include <pcl/impl/pcl_base.hpp>

#ifndef PSS_NO_PRECOMPILE
template class pcl::Feature<pcl::PointXYZ, pss::PointEllipsoid>;
template class pcl::Feature<pcl::PointNormal, pss::PointEllipsoid>;
template class pss::CovarianceEllipsoidEstimation<pcl::PointXYZ>;
template class pss::CovarianceEllipsoidEstimation<pcl::PointNormal>;
#endif
