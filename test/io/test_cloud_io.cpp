// Unit tests of pss::io (modules/io/include/pss/io/cloud_io.h).
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "support/scratch_dir.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace fs = std::filesystem;

namespace {

class CloudIo : public pss::test::ScratchDirTest {
protected:
  const char* prefix() const override { return "pss_io_test"; }
  void write(const std::string& name, const std::string& text) const { std::ofstream(path(name)) << text; }
};

template <typename F>
std::string messageOf(F f) {
  try {
    f();
  } catch (const pcl::PCLException& e) {
    return e.what();
  }
  return "<no exception>";
}

pcl::PointCloud<pss::PointEllipsoid> ellipsoids() {
  pcl::PointCloud<pss::PointEllipsoid> c;
  for (int i = 0; i < 5; ++i) {
    pss::PointEllipsoid p;
    p.x = 0.1f * i;
    p.y = -0.2f * i;
    p.z = 1.0f + i;
    p.normal_x = 0.0f;
    p.normal_y = 0.0f;
    p.normal_z = 1.0f;
    p.t1_x = 1.0f, p.t1_y = 0.0f, p.t1_z = 0.0f;
    p.t2_x = 0.0f, p.t2_y = 1.0f, p.t2_z = 0.0f;
    p.a1 = 0.3f + i, p.a2 = 0.2f, p.a3 = 0.05f;
    c.push_back(p);
  }
  return c;
}

TEST_F(CloudIo, FormatFromPathIsCaseInsensitiveAndRejectsOthers) {
  EXPECT_EQ(pss::io::formatFromPath("a/b.PCD"), pss::io::CloudFormat::Pcd);
  EXPECT_EQ(pss::io::formatFromPath("x.ply"), pss::io::CloudFormat::Ply);
  EXPECT_THROW(pss::io::formatFromPath("x.xyz"), pss::InvalidInputError);
  EXPECT_THROW(pss::io::formatFromPath("noext"), pss::InvalidInputError);
  EXPECT_NE(messageOf([] { pss::io::formatFromPath("scan.obj"); }).find("'scan.obj'"), std::string::npos);
}

TEST_F(CloudIo, EllipsoidRoundTripPcdAndPly) {
  const auto in = ellipsoids();
  for (const char* name : {"e.pcd", "e.ply"}) {
    for (bool binary : {true, false}) {
      pss::io::saveCloud(path(name), in, binary);
      pcl::PCLPointCloud2 blob;
      pss::io::loadCloud(path(name), blob);
      const auto f = pss::io::describeFields(blob);
      EXPECT_TRUE(f.has_ellipsoid && f.has_normals && f.has_xyz) << name << ": " << f.list();
      EXPECT_FALSE(f.has_radius);
      pcl::PointCloud<pss::PointEllipsoid> out;
      pss::io::loadCloud(path(name), out);
      ASSERT_EQ(out.size(), in.size());
      for (std::size_t i = 0; i < in.size(); ++i) {
        EXPECT_FLOAT_EQ(out[i].z, in[i].z);
        EXPECT_FLOAT_EQ(out[i].a1, in[i].a1);
        EXPECT_FLOAT_EQ(out[i].t2_y, in[i].t2_y);
        EXPECT_FLOAT_EQ(out[i].normal_z, in[i].normal_z);
      }
    }
  }
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(CloudIo, PlyHeaderComments) {
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(1, 2, 3));
  pcl::PCLPointCloud2 blob;
  pss::io::toPackedCloud2(c, blob);
  pss::io::SaveOptions o;
  o.comments = {"colour map: cool-warm", "range: 0 1"};
  for (bool binary : {true, false}) {
    o.binary = binary;
    pss::io::saveCloud(path("c.ply"), blob, o);
    std::ifstream in(path("c.ply"), std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t end = text.find("end_header");
    EXPECT_LT(text.find("comment colour map: cool-warm\ncomment range: 0 1\n"), end);
    pcl::PointCloud<pcl::PointXYZ> back;
    pss::io::loadCloud(path("c.ply"), back);
    ASSERT_EQ(back.size(), 1u);
    EXPECT_EQ(back[0].z, 3.0f);
  }
  o.comments = {"two\nlines"};
  EXPECT_THROW(pss::io::saveCloud(path("d.ply"), blob, o), pss::InvalidInputError);
  o.comments = {"pcd"};
  EXPECT_THROW(pss::io::saveCloud(path("d.pcd"), blob, o), pss::InvalidInputError);
  EXPECT_FALSE(fs::exists(path("d.ply")));
  EXPECT_FALSE(fs::exists(path("d.pcd")));
}

TEST_F(CloudIo, PackedBlobHasNoPadding) {
  pcl::PointCloud<pcl::PointNormal> c;
  c.resize(3);
  pcl::PCLPointCloud2 blob;
  pss::io::toPackedCloud2(c, blob);
  EXPECT_EQ(blob.point_step, 7u * 4u);
  EXPECT_EQ(blob.fields.size(), 7u);
  EXPECT_EQ(blob.data.size(), 3u * 7u * 4u);
  pss::io::saveCloud(path("n.pcd"), c);
  std::ifstream in(path("n.pcd"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("FIELDS x y z normal_x normal_y normal_z curvature\n"), std::string::npos);
}

TEST_F(CloudIo, MissingRequiredFieldNamesFileAndField) {
  write("xyz.pcd",
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  pcl::PointCloud<pcl::PointNormal> n;
  const std::string m = messageOf([&] { pss::io::loadCloud(path("xyz.pcd"), n); });
  EXPECT_NE(m.find("xyz.pcd"), std::string::npos) << m;
  EXPECT_NE(m.find("'normal_x'"), std::string::npos) << m;
  EXPECT_THROW(pss::io::loadCloud(path("xyz.pcd"), n), pss::InvalidInputError);
  pcl::PointCloud<pss::PointRadius> r;
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("xyz.pcd"), r); }).find("'radius'"), std::string::npos);
  pcl::PointCloud<pcl::PointXYZ> x;
  pss::io::loadCloud(path("xyz.pcd"), x);
  ASSERT_EQ(x.size(), 2u);
  EXPECT_FLOAT_EQ(x[1].y, 5.0f);
  EXPECT_TRUE(x.is_dense);
}

TEST_F(CloudIo, AbsentOptionalNormalsAreNaN) {
  write("r.pcd", "VERSION 0.7\nFIELDS x y z radius\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\n"
                 "POINTS 1\nDATA ascii\n1 2 3 0.5\n");
  pcl::PointCloud<pss::PointRadius> r;
  pss::io::loadCloud(path("r.pcd"), r);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_FLOAT_EQ(r[0].radius, 0.5f);
  EXPECT_TRUE(std::isnan(r[0].normal_x));
}

TEST_F(CloudIo, DoublePlyPropertiesAreConverted) {
  write("d.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\n"
                 "property float nx\nproperty float ny\nproperty float nz\nend_header\n"
                 "0.123456789012 2 3 0 0 1\n4 5 6 0 1 0\n");
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud(path("d.ply"), blob);
  EXPECT_TRUE(pss::io::describeFields(blob).has_normals);
  pcl::PointCloud<pcl::PointNormal> c;
  pss::io::fromCloud2(blob, c, "d.ply");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_FLOAT_EQ(c[0].x, 0.123456789012f);
  EXPECT_FLOAT_EQ(c[1].z, 6.0f);
  EXPECT_FLOAT_EQ(c[1].normal_y, 1.0f);
}

// Range scans (Stanford's bun000.ply) list their vertices in a range_grid element: PCL's reader
// returns the organized grid, NaN where a cell has no vertex, which is what the check accepts.
TEST_F(CloudIo, RangeGridPlyLoadsOrganized) {
  write("r.ply", "ply\nformat ascii 1.0\nobj_info num_cols 2\nobj_info num_rows 2\nelement vertex 3\n"
                 "property float x\nproperty float y\nproperty float z\nelement range_grid 4\n"
                 "property list uchar int vertex_indices\nend_header\n"
                 "0 0 1\n1 0 1\n0 1 1\n1 0\n1 1\n0\n1 2\n");
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud(path("r.ply"), blob);
  EXPECT_EQ(blob.width * blob.height, 4u);
  EXPECT_EQ(blob.height, 2u);
  pcl::PointCloud<pcl::PointXYZ> c;
  pss::io::fromCloud2(blob, c, "r.ply");
  int finite = 0;
  for (const auto& p : c) finite += std::isfinite(p.x) ? 1 : 0;
  EXPECT_EQ(finite, 3);
  EXPECT_FALSE(c.is_dense);
}

TEST_F(CloudIo, BundledFilesDescribeTheirFields) {
  pcl::PCLPointCloud2 blob;
  pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/bun0.pcd", blob);
  auto f = pss::io::describeFields(blob);
  EXPECT_EQ(f.points, 397u);
  EXPECT_TRUE(f.has_normals && f.has_curvature);
  EXPECT_FALSE(f.has_radius || f.has_ellipsoid);
  pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/sphere_1k.ply", blob);
  f = pss::io::describeFields(blob);
  EXPECT_EQ(f.points, 1050u);
  EXPECT_TRUE(f.has_normals) << f.list();
  pss::io::loadCloud(std::string(PSS_DATA_DIR) + "/milk.pcd", blob);  // binary_compressed
  f = pss::io::describeFields(blob);
  EXPECT_EQ(f.points, 13704u);
  EXPECT_FALSE(f.has_normals);
}

TEST_F(CloudIo, OrganizedCloudStaysOrganized) {
  pcl::PointCloud<pcl::PointXYZ> c(4, 3);
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = pcl::PointXYZ(i, 2.0f * i, 1.0f);
  c[5].x = std::numeric_limits<float>::quiet_NaN();
  c.is_dense = false;
  pss::io::saveCloud(path("o.pcd"), c);
  pcl::PointCloud<pcl::PointXYZ> d;
  pss::io::loadCloud(path("o.pcd"), d);
  EXPECT_EQ(d.width, 4u);
  EXPECT_EQ(d.height, 3u);
  EXPECT_FALSE(d.is_dense);
  EXPECT_FLOAT_EQ(d[7].y, 14.0f);
}

TEST_F(CloudIo, MalformedFilesThrowIOErrorNamingTheProblem) {
  pcl::PointCloud<pss::PointEllipsoid> cloud;
  for (int k = 0; k < 400; ++k) cloud += ellipsoids();  // big enough to outgrow PCL's padding of the file
  for (std::size_t i = 0; i < cloud.size(); ++i) cloud[i].y = std::sin(0.37f * i);  // not too compressible
  pss::io::saveCloud(path("b.pcd"), cloud);
  fs::resize_file(path("b.pcd"), fs::file_size(path("b.pcd")) / 2);  // PCL pads binary files: cut deep
  pcl::PCLPointCloud2 blob;
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("b.pcd"), blob); }).find("truncated"), std::string::npos);

  pcl::PCDWriter w;
  pcl::PCLPointCloud2 packed;
  pss::io::toPackedCloud2(cloud, packed);
  ASSERT_EQ(w.writeBinaryCompressed(path("c.pcd"), packed), 0);
  fs::resize_file(path("c.pcd"), fs::file_size(path("c.pcd")) / 2);
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("c.pcd"), blob); }).find("truncated"), std::string::npos);

  pss::io::saveCloud(path("b.ply"), cloud);
  fs::resize_file(path("b.ply"), fs::file_size(path("b.ply")) - 10);
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("b.ply"), blob); }).find("truncated"), std::string::npos);

  write("wh.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("wh.pcd"), blob); }).find("POINTS (2)"), std::string::npos);
  write("nn.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 five 6\n");
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("nn.pcd"), blob); }).find("'five'"), std::string::npos);
  // Headers that PCL's reader would read otherwise than the check does (its state carries from
  // line to line, it splits at spaces, tabs and CRs only, it matches DATA in lower case and adds
  // sizes in int): each is refused, naming the problem.
  const std::string tail = "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  const std::vector<std::pair<std::string, std::string>> headers = {
      {"VERSION 0.7\nFIELDS x y z w\nCOLUMNS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + tail, "appears twice"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nSIZE 4 4 4\n" + tail, "appears twice"},
      {"FIELDS x y z\nTYPE F F F\nSIZE 4 4 4\nCOUNT 1 1 1\n" + tail, "comes after TYPE"},
      {"FIELDS x y\vz\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + tail, "byte 0x0b"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA BINARY\n123456789012",
       "DATA 'BINARY'"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 2147483648\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA ascii\n",
       "COUNT of field 'z' is too large"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
       "VIEWPOINT needs 7 numbers"},
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\nCOLUMNS a b\n",
       "header key COLUMNS"},  // PCL reads on past DATA: the fuzz crash of CI
      {"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n\n# x\nSIZE 4\n",
       "header key SIZE"},
      {std::string("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 1\nPOINTS 100\nDATA binary_compressed\n") +
           std::string("\x04\x00\x00\x00\xb0\x04\x00\x00\x00\x00\x00\x00", 12),
       "cannot unpack to 1200"}};
  for (std::size_t k = 0; k < headers.size(); ++k) {
    write("h.pcd", headers[k].first);
    const std::string m = messageOf([&] { pss::io::loadCloud(path("h.pcd"), blob); });
    EXPECT_NE(m.find("h.pcd"), std::string::npos) << k << ": " << m;
    EXPECT_NE(m.find(headers[k].second), std::string::npos) << k << ": " << m;
  }
  write("z.pcd", "");
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("z.pcd"), blob); }).find("empty"), std::string::npos);
  write("g.ply", "plx\n");
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("g.ply"), blob); }).find("'ply'"), std::string::npos);
  write("nv.ply", "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n");
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("nv.ply"), blob); }).find("element vertex"), std::string::npos);
  // A list property in the vertices: a lower bound on the size still refuses a huge count
  // (PCL's reader would allocate count x point size first; found by fuzzing).
  write("lv.ply", "ply\nformat ascii 1.0\nelement vertex 2000000000\nproperty list uchar int idx\nproperty float x\n"
                  "property float y\nproperty float z\nend_header\n1 0 1 2 3\n");
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("lv.ply"), blob); }).find("at least 16000000000 bytes"), std::string::npos);
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("none.pcd"), blob); }).find("does not exist"), std::string::npos);
  EXPECT_THROW(pss::io::loadCloud(path("z.pcd"), blob), pss::IOError);
}

TEST_F(CloudIo, UnreadableFileNamesTheReason) {
  if (::geteuid() == 0) GTEST_SKIP() << "root reads every file";
  write("locked.pcd", "VERSION 0.7\n");
  fs::permissions(path("locked.pcd"), fs::perms::none);
  pcl::PCLPointCloud2 blob;
  EXPECT_NE(messageOf([&] { pss::io::loadCloud(path("locked.pcd"), blob); }).find("cannot be read"), std::string::npos);
}

TEST_F(CloudIo, SaveIsAtomicAndLeavesNoPartialFile) {
  pcl::PointCloud<pcl::PointXYZ> empty;
  EXPECT_THROW(pss::io::saveCloud(path("empty.pcd"), empty), pss::InvalidInputError);
  EXPECT_FALSE(fs::exists(path("empty.pcd")));
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(1, 2, 3));
  EXPECT_THROW(pss::io::saveCloud(path("nodir/x.pcd"), c), pss::IOError);
  EXPECT_THROW(pss::io::saveCloud(path("x.txt"), c), pss::InvalidInputError);
  fs::create_directory(path("sub.pcd"));
  EXPECT_THROW(pss::io::saveCloud(path("sub.pcd"), c), pss::IOError);

  // A failed save leaves an existing file untouched.
  write("keep.pcd", "old");
  EXPECT_THROW(pss::io::saveCloud(path("keep.pcd"), empty), pss::InvalidInputError);
  std::ifstream keep(path("keep.pcd"));
  std::string text;
  keep >> text;
  EXPECT_EQ(text, "old");
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(CloudIo, SaveOverTheInputFileAndPermissions) {
  const mode_t old = ::umask(022);
  pss::io::saveCloud(path("self.pcd"), ellipsoids());
  struct stat st;
  ASSERT_EQ(::stat(path("self.pcd").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
  ::umask(old);
  pcl::PointCloud<pss::PointEllipsoid> c;
  pss::io::loadCloud(path("self.pcd"), c);
  for (auto& p : c) p.x += 1.0f;
  pss::io::saveCloud(path("self.pcd"), c);
  pcl::PointCloud<pss::PointEllipsoid> d;
  pss::io::loadCloud(path("self.pcd"), d);
  ASSERT_EQ(d.size(), 5u);
  EXPECT_FLOAT_EQ(d[2].x, 1.2f);
  EXPECT_EQ(temporaries(), 0);
}

TEST_F(CloudIo, ViewpointSurvivesTypedRoundTrip) {
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(1, 2, 3));
  c.sensor_origin_ = Eigen::Vector4f(1, 2, 3, 0);
  pss::io::saveCloud(path("v.pcd"), c);
  pcl::PointCloud<pcl::PointXYZ> d;
  pss::io::loadCloud(path("v.pcd"), d);
  EXPECT_FLOAT_EQ(d.sensor_origin_.y(), 2.0f);
}

}  // namespace
