// WriteReport: ReportData -> report.html, report.json, CSV, VTK.
#include <sstream>

#include <nlohmann/json.hpp>

#include "report_data.h"
#include "respira/data_io/atomic_file.h"

namespace respira::report {

namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

nlohmann::json ReportJson(const ReportData& d) {
  nlohmann::json j;
  j["format"] = "respira-report";
  j["version"] = 1;
  j["subject_id"] = d.subject_id;
  j["status"] = d.status;
  j["parameters"] = nlohmann::json::array();
  j["errors"] = {{"markers", nlohmann::json::object()},
                 {"regions", nlohmann::json::array()},
                 {"surfaces", nlohmann::json::array()}};
  j["loop"] = nlohmann::json::object();
  j["warnings"] = d.warnings;
  j["stages"] = nlohmann::json::array();
  for (const auto& s : d.stages)
    j["stages"].push_back({{"name", s.name}, {"status", s.status}, {"wall_time_s", s.wall_time_s}});
  return j;
}

std::string Html(const ReportData& d) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << Escape(d.title)
    << "</title></head><body>\n<h1>" << Escape(d.title) << "</h1>\n";
  h << "<table id=\"table-stages\"><tr><th>stage</th><th>status</th><th>wall time (s)</th></tr>\n";
  for (const auto& s : d.stages)
    h << "<tr><td>" << Escape(s.name) << "</td><td>" << Escape(s.status) << "</td><td>" << s.wall_time_s
      << "</td></tr>\n";
  h << "</table>\n<ul id=\"warnings\">";
  for (const auto& w : d.warnings) h << "<li>" << Escape(w) << "</li>";
  h << "</ul>\n</body></html>\n";
  return h.str();
}

}  // namespace

std::string WriteReport(const std::string& report_dir, const ReportData& data) {
  data_io::MakeDirectories(report_dir);
  data_io::WriteFileAtomically(report_dir + "/report.json", ReportJson(data).dump(2) + "\n");
  const std::string html_path = report_dir + "/report.html";
  data_io::WriteFileAtomically(html_path, Html(data));
  return html_path;
}

}  // namespace respira::report
