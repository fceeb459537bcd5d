// Explicit instantiations of the proxy reduction adapter (skipped under PSS_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <pss/common/point_types.h>
#include <pss/reduction/proxy_reduction.h>
#include <pss/reduction/impl/proxy_reduction.hpp>

#include <pcl/impl/pcl_base.hpp>

#ifndef PSS_NO_PRECOMPILE
template class pss::ProxyReduction<pcl::PointXYZ>;
template class pss::ProxyReduction<pcl::PointXYZI>;
template class pss::ProxyReduction<pcl::PointNormal>;
template class pss::ProxyReduction<pss::PointRadius>;
template class pss::ProxyReduction<pss::PointEllipsoid>;
#endif
