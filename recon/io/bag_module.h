// envrecon's ROS bag module (libenvrecon_bag.so, loaded on first use:
// recon/base/module.h): ROS 1 bags read and written with Debian's rosbag
// storage library and the tf lookups made with tf2's BufferCore, so the
// rest of envrecon never links ROS (24 shared libraries). recon/io/bag.h is
// the API; these are the module's plain data and entry points, called
// only from recon/io/bag.cpp (both built by this project with one compiler,
// so C++ types cross; no exception does).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace envrecon::bag {

// A sensor_msgs/LaserScan.
struct Scan {
  double stamp = 0;          // header.stamp, s
  std::string frame_id;
  double angle_min = 0, angle_max = 0, angle_increment = 0;  // rad
  double time_increment = 0, scan_time = 0;                  // s
  double range_min = 0, range_max = 0;                       // m
  std::vector<float> ranges;
  size_t index = 0;          // its place among the topic's messages in the bag
  double bag_time = 0;       // when the bag received it (writing: 0 for its stamp)
};

// One joint's position in a sensor_msgs/JointState.
struct JointSample {
  double stamp = 0;
  double position = 0;
};

// One geometry_msgs/TransformStamped of /tf or /tf_static: parent_from_child.
struct Transform {
  double stamp = 0;
  std::string parent, child;
  double translation[3] = {0, 0, 0};
  double rotation_xyzw[4] = {0, 0, 0, 1};
  bool is_static = false;
};

struct Contents {
  std::vector<Scan> scans;               // the scan topic's, in bag order
  std::vector<JointSample> joint;        // the named joint's, in bag order
  std::vector<Transform> transforms;     // /tf and /tf_static, in bag order
  size_t joint_messages = 0;             // JointState messages read (with or without the joint)
  std::vector<std::string> topics;       // every topic in the bag, "name (type)"
};

struct Query {
  std::string scan_topic = "/scan";
  std::string joint_name;                // empty: no joint states read
  std::string joint_topic = "/joint_states";  // written by envrecon_bag_write; any JointState topic is read
  std::string compression = "lz4";             // writing: the chunks' "none", "lz4" or "bz2"
};

}  // namespace envrecon::bag

extern "C" {
// Reads `path`: the scan topic's LaserScans, the joint's positions from
// every sensor_msgs/JointState topic, every tf2_msgs/TFMessage of /tf and
// /tf_static. 0, or 1 with a message naming the file and what failed.
int envrecon_bag_read(const char* path, const envrecon::bag::Query* query, envrecon::bag::Contents* out, char* message,
                      size_t size);
// Writes `in` as a new bag (LZ4 chunks): scans on the scan topic, the joint on
// the joint topic, transforms on /tf and /tf_static. 0, or 1 with a message.
int envrecon_bag_write(const char* path, const envrecon::bag::Query* query, const envrecon::bag::Contents* in, char* message,
                       size_t size);
// tf2::BufferCore over `in`'s transforms: target_from_source at each of the
// `n` times, 7 numbers each (x y z qx qy qz qw) into `poses`; ok[i] = 0 where
// tf cannot answer (the first such reason in `message`). Returns 0, or 1
// when nothing could be looked up.
int envrecon_tf_lookup(const envrecon::bag::Contents* in, const char* target, const char* source, const double* times,
                       size_t n, double* poses, unsigned char* ok, char* message, size_t size);
}
