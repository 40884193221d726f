#include "common/envs/traffic/traffic_networks.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "common/envs/traffic/sumo_session.h"
#include "common/envs/traffic/traffic_common.h"

namespace cher::envs::traffic::internal {
namespace {

// netconvert settings both networks share: no internal junction lanes (the edges' lengths add
// up to the road's length exactly), no U-turns, no schema lookups.
void Convert(const std::string& netconvert, const std::string& nodes, const std::string& edges,
             const std::string& out, const std::string& log_path) {
  RunTool({netconvert, "--node-files", nodes, "--edge-files", edges, "--output-file", out,
           "--no-internal-links", "true", "--no-turnarounds", "true", "--xml-validation", "never",
           "--offset.disable-normalization", "true"},
          log_path);
}

}  // namespace

std::string RingNetwork(const std::string& dir, double length_m, const std::string& netconvert,
                        const std::string& log_path) {
  const long centimetres = std::lround(length_m * 100.0);
  const std::string stem = dir + "/ring_" + std::to_string(centimetres);
  const std::string net = stem + ".net.xml";
  if (std::filesystem::exists(net)) return net;

  // four arc edges on a circle; their length is set explicitly so the ring is exactly length_m
  const double length = static_cast<double>(centimetres) / 100.0;
  const double radius = length / (2.0 * std::numbers::pi);
  const auto point = [radius](double angle) {
    char text[64];
    std::snprintf(text, sizeof(text), "%.3f,%.3f", radius * std::cos(angle),
                  radius * std::sin(angle));
    return std::string(text);
  };
  std::ostringstream nodes;
  std::ostringstream edges;
  nodes << "<nodes>\n";
  edges << "<edges>\n";
  for (int i = 0; i < kRingEdges; ++i) {
    const double start = 2.0 * std::numbers::pi * i / kRingEdges;
    const std::string xy = point(start);
    nodes << "  <node id=\"n" << i << "\" x=\"" << xy.substr(0, xy.find(',')) << "\" y=\""
          << xy.substr(xy.find(',') + 1) << "\" type=\"priority\"/>\n";
    edges << "  <edge id=\"e" << i << "\" from=\"n" << i << "\" to=\"n" << (i + 1) % kRingEdges
          << "\" numLanes=\"1\" speed=\"30\" length=\"" << length / kRingEdges << "\" shape=\"";
    constexpr int kSegments = 16;
    for (int k = 0; k <= kSegments; ++k) {
      edges << (k == 0 ? "" : " ")
            << point(start + 2.0 * std::numbers::pi * k / (kSegments * kRingEdges));
    }
    edges << "\"/>\n";
  }
  nodes << "</nodes>\n";
  edges << "</edges>\n";
  WriteTextFile(stem + ".nod.xml", nodes.str());
  WriteTextFile(stem + ".edg.xml", edges.str());
  Convert(netconvert, stem + ".nod.xml", stem + ".edg.xml", net, log_path);
  return net;
}

std::string RingAdditional(const std::string& dir) {
  std::ostringstream add;
  add << "<additional>\n" << VehicleTypesXml();
  for (int i = 0; i < kRingEdges; ++i) {
    add << "  <route id=\"r" << i << "\" edges=\"";
    for (int k = 0; k < kRingEdges; ++k) add << (k == 0 ? "" : " ") << "e" << (i + k) % kRingEdges;
    add << "\"/>\n";
  }
  for (int i = 0; i < kRingEdges; ++i) {
    add << "  <rerouter id=\"rr" << i << "\" edges=\"e" << i
        << "\">\n    <interval begin=\"0\" end=\"1e12\"><routeProbReroute id=\"r" << i
        << "\" probability=\"1\"/></interval>\n  </rerouter>\n";
  }
  add << "</additional>\n";
  const std::string path = dir + "/ring.add.xml";
  WriteTextFile(path, add.str());
  return path;
}

std::string HighwayNetwork(const std::string& dir, const HighwayLayout& layout,
                           const std::string& netconvert, const std::string& log_path) {
  const double end = layout.highway_length_m + layout.slow_length_m;
  std::ostringstream nodes;
  nodes << "<nodes>\n  <node id=\"a\" x=\"0\" y=\"0\"/>\n  <node id=\"b\" x=\""
        << layout.highway_length_m << "\" y=\"0\" type=\"priority\"/>\n  <node id=\"c\" x=\"" << end
        << "\" y=\"0\"/>\n</nodes>\n";
  std::ostringstream edges;
  edges << "<edges>\n  <edge id=\"hw\" from=\"a\" to=\"b\" numLanes=\"1\" speed=\""
        << layout.highway_speed_mps << "\"/>\n  <edge id=\"slow\" from=\"b\" to=\"c\" "
        << "numLanes=\"1\" speed=\"" << layout.slow_speed_mps << "\"/>\n</edges>\n";
  const std::string stem = dir + "/highway";
  WriteTextFile(stem + ".nod.xml", nodes.str());
  WriteTextFile(stem + ".edg.xml", edges.str());
  Convert(netconvert, stem + ".nod.xml", stem + ".edg.xml", stem + ".net.xml", log_path);
  return stem + ".net.xml";
}

std::string HighwayAdditional(const std::string& dir) {
  const std::string path = dir + "/highway.add.xml";
  WriteTextFile(path, "<additional>\n" + VehicleTypesXml() +
                          "  <route id=\"r\" edges=\"hw slow\"/>\n</additional>\n");
  return path;
}

}  // namespace cher::envs::traffic::internal
