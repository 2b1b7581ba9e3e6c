// envrecon's ROS bag module: see recon/io/bag_module.h. Debian's rosbag
// storage (rosbag::Bag, rosbag::View), the message headers of
// sensor_msgs, tf2_msgs and geometry_msgs, and tf2::BufferCore.
#include "recon/io/bag_module.h"

#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "recon/base/module.h"

namespace {

using namespace envrecon::bag;

int Fail(const std::string& text, char* message, size_t size) { return envrecon::ModuleFail(text, message, size); }

ros::Time Stamp(double t) {
  // ros::Time holds no negative time, and tf reads time 0 as "the latest".
  if (!(t > 0) || !std::isfinite(t) || t > 4e9) throw std::runtime_error("stamp " + std::to_string(t) + " s is not a ROS time (0 < t < 4e9)");
  return ros::Time(t);
}

geometry_msgs::TransformStamped ToMsg(const Transform& t) {
  geometry_msgs::TransformStamped m;
  m.header.stamp = Stamp(t.stamp);
  m.header.frame_id = t.parent;
  m.child_frame_id = t.child;
  m.transform.translation.x = t.translation[0];
  m.transform.translation.y = t.translation[1];
  m.transform.translation.z = t.translation[2];
  m.transform.rotation.x = t.rotation_xyzw[0];
  m.transform.rotation.y = t.rotation_xyzw[1];
  m.transform.rotation.z = t.rotation_xyzw[2];
  m.transform.rotation.w = t.rotation_xyzw[3];
  return m;
}

}  // namespace

extern "C" int envrecon_bag_read(const char* path, const Query* query, Contents* out, char* message, size_t size) {
  const std::string file = path;
  try {
    rosbag::Bag bag;
    bag.open(file, rosbag::bagmode::Read);
    rosbag::View view(bag);
    std::set<std::string> topics;
    for (const rosbag::ConnectionInfo* c : view.getConnections()) topics.insert(c->topic + " (" + c->datatype + ")");
    out->topics.assign(topics.begin(), topics.end());
    size_t scan_index = 0;
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      const std::string& type = m.getDataType();
      if (topic == query->scan_topic) {
        auto s = m.instantiate<sensor_msgs::LaserScan>();
        if (!s) return Fail(file + ": topic " + topic + " carries " + type + ", not sensor_msgs/LaserScan", message, size);
        Scan scan;
        scan.stamp = s->header.stamp.toSec();
        scan.frame_id = s->header.frame_id;
        scan.angle_min = s->angle_min, scan.angle_max = s->angle_max, scan.angle_increment = s->angle_increment;
        scan.time_increment = s->time_increment, scan.scan_time = s->scan_time;
        scan.range_min = s->range_min, scan.range_max = s->range_max;
        scan.ranges = s->ranges;
        scan.index = scan_index++;
        scan.bag_time = m.getTime().toSec();
        out->scans.push_back(std::move(scan));
      } else if (type == "sensor_msgs/JointState" && !query->joint_name.empty()) {
        auto j = m.instantiate<sensor_msgs::JointState>();
        ++out->joint_messages;
        for (size_t k = 0; k < j->name.size(); ++k)
          if (j->name[k] == query->joint_name) {
            if (k >= j->position.size())
              return Fail(file + ": " + topic + " message at " + std::to_string(m.getTime().toSec()) + " s: joint " +
                              query->joint_name + " has no position (" + std::to_string(j->position.size()) + " positions for " +
                              std::to_string(j->name.size()) + " names)",
                          message, size);
            out->joint.push_back({j->header.stamp.toSec(), j->position[k]});
          }
      } else if (type == "tf2_msgs/TFMessage" && (topic == "/tf" || topic == "/tf_static")) {
        auto tf = m.instantiate<tf2_msgs::TFMessage>();
        for (const geometry_msgs::TransformStamped& t : tf->transforms) {
          Transform x;
          x.stamp = t.header.stamp.toSec();
          x.parent = t.header.frame_id, x.child = t.child_frame_id;
          x.translation[0] = t.transform.translation.x, x.translation[1] = t.transform.translation.y,
          x.translation[2] = t.transform.translation.z;
          x.rotation_xyzw[0] = t.transform.rotation.x, x.rotation_xyzw[1] = t.transform.rotation.y,
          x.rotation_xyzw[2] = t.transform.rotation.z, x.rotation_xyzw[3] = t.transform.rotation.w;
          x.is_static = topic == "/tf_static";
          out->transforms.push_back(std::move(x));
        }
      }
    }
    bag.close();
    return 0;
  } catch (const rosbag::BagUnindexedException& e) {
    return Fail(file + ": not a complete bag (no index: truncated, or its recording did not end; `rosbag reindex` "
                "repairs it): " + e.what(), message, size);
  } catch (const rosbag::BagException& e) {
    return Fail(file + ": not a readable ROS bag (rosbag: " + std::string(e.what()) + ")", message, size);
  } catch (const std::exception& e) {
    return Fail(file + ": not a readable ROS bag (" + std::string(e.what()) + ")", message, size);
  }
}

extern "C" int envrecon_bag_write(const char* path, const Query* query, const Contents* in, char* message, size_t size) {
  const std::string file = path;
  try {
    rosbag::Bag bag;
    bag.open(file, rosbag::bagmode::Write);
    if (query->compression == "lz4") bag.setCompression(rosbag::compression::LZ4);
    else if (query->compression == "bz2") bag.setCompression(rosbag::compression::BZ2);
    else if (query->compression == "none") bag.setCompression(rosbag::compression::Uncompressed);
    else return Fail(file + ": unknown compression '" + query->compression + "' (none, lz4, bz2)", message, size);
    // Bags are ordered by time: the messages of all topics merged by stamp.
    struct Item {
      double t;
      int kind;  // 0 static tf, 1 tf, 2 joint, 3 scan
      size_t i;
    };
    std::vector<Item> items;
    for (size_t i = 0; i < in->transforms.size(); ++i) items.push_back({in->transforms[i].stamp, in->transforms[i].is_static ? 0 : 1, i});
    for (size_t i = 0; i < in->joint.size(); ++i) items.push_back({in->joint[i].stamp, 2, i});
    for (size_t i = 0; i < in->scans.size(); ++i)
      items.push_back({in->scans[i].bag_time > 0 ? in->scans[i].bag_time : in->scans[i].stamp, 3, i});
    std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.t < b.t; });
    for (const Item& it : items) {
      const ros::Time when = Stamp(it.t);
      if (it.kind <= 1) {
        tf2_msgs::TFMessage m;
        m.transforms.push_back(ToMsg(in->transforms[it.i]));
        bag.write(it.kind == 0 ? "/tf_static" : "/tf", when, m);
      } else if (it.kind == 2) {
        sensor_msgs::JointState m;
        m.header.stamp = when;
        m.name = {query->joint_name};
        m.position = {in->joint[it.i].position};
        bag.write(query->joint_topic, when, m);
      } else {
        const Scan& s = in->scans[it.i];
        sensor_msgs::LaserScan m;
        m.header.stamp = Stamp(s.stamp);
        m.header.seq = static_cast<uint32_t>(it.i);
        m.header.frame_id = s.frame_id;
        m.angle_min = static_cast<float>(s.angle_min), m.angle_max = static_cast<float>(s.angle_max);
        m.angle_increment = static_cast<float>(s.angle_increment);
        m.time_increment = static_cast<float>(s.time_increment), m.scan_time = static_cast<float>(s.scan_time);
        m.range_min = static_cast<float>(s.range_min), m.range_max = static_cast<float>(s.range_max);
        m.ranges = s.ranges;
        bag.write(query->scan_topic, when, m);
      }
    }
    bag.close();
    return 0;
  } catch (const std::exception& e) {
    return Fail(file + ": cannot write the bag (" + std::string(e.what()) + ")", message, size);
  }
}

extern "C" int envrecon_tf_lookup(const Contents* in, const char* target, const char* source, const double* times, size_t n,
                                  double* poses, unsigned char* ok, char* message, size_t size) {
  try {
    double lo = 0, hi = 0;
    for (size_t i = 0; i < in->transforms.size(); ++i) {
      const double t = in->transforms[i].stamp;
      lo = i ? std::min(lo, t) : t, hi = i ? std::max(hi, t) : t;
    }
    // The whole bag in the cache (tf's default keeps 10 s).
    tf2::BufferCore buffer(ros::Duration(std::max(10.0, hi - lo + 10.0)));
    for (const Transform& t : in->transforms) buffer.setTransform(ToMsg(t), "bag", t.is_static);
    size_t found = 0;
    std::string first_error;
    for (size_t i = 0; i < n; ++i) {
      ok[i] = 0;
      try {
        const geometry_msgs::TransformStamped x = buffer.lookupTransform(target, source, Stamp(times[i]));
        const double v[7] = {x.transform.translation.x, x.transform.translation.y, x.transform.translation.z,
                             x.transform.rotation.x,    x.transform.rotation.y,    x.transform.rotation.z,
                             x.transform.rotation.w};
        std::copy(v, v + 7, poses + 7 * i);
        ok[i] = 1;
        ++found;
      } catch (const tf2::TransformException& e) {
        if (first_error.empty()) first_error = e.what();
      }
    }
    if (!first_error.empty()) Fail(first_error, message, size);
    return found || n == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    return Fail(e.what(), message, size);
  }
}
