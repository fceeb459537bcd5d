// Explicit instantiations of the floater resampling adapter (skipped under PSS_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <pss/common/point_types.h>
#include <pss/floaters/floater_resampling.h>
#include <pss/floaters/impl/floater_resampling.hpp>

#include <pcl/impl/pcl_base.hpp>

#ifndef PSS_NO_PRECOMPILE
template class pss::FloaterResampling<pcl::PointXYZ>;
template class pss::FloaterResampling<pcl::PointXYZI>;
template class pss::FloaterResampling<pcl::PointNormal>;
template class pss::FloaterResampling<pss::PointRadius>;
template class pss::FloaterResampling<pss::PointEllipsoid>;
#endif
