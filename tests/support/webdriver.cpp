#include "webdriver.hpp"

#include <arpa/inet.h>
#include <httplib.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <thread>

namespace pom::test {
namespace {

using nlohmann::json;
constexpr const char* kChromium = "/usr/bin/chromium";
constexpr const char* kDriver = "/usr/bin/chromedriver";

//! A TCP port nothing listens on now (bound to 0, then released).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  ::close(fd);
  return port;
}

std::string base64_decode(const std::string& in) {
  std::string out;
  int bits = 0;
  std::uint32_t value = 0;  // only the low 14 bits are ever needed (UBSan: no signed overflow)
  for (const char c : in) {
    std::uint32_t d;
    if (c >= 'A' && c <= 'Z') {
      d = c - 'A';
    } else if (c >= 'a' && c <= 'z') {
      d = c - 'a' + 26;
    } else if (c >= '0' && c <= '9') {
      d = c - '0' + 52;
    } else if (c == '+') {
      d = 62;
    } else if (c == '/') {
      d = 63;
    } else {
      continue;  // '=' padding, line breaks
    }
    value = ((value << 6) | d) & 0x3fffu;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(char((value >> bits) & 0xff));
    }
  }
  return out;
}

}  // namespace

std::string browser_missing() {
  for (const char* p : {kChromium, kDriver}) {
    if (!std::filesystem::exists(p)) {
      return std::string(p) +
             " is not installed (launch_scripts/setup.sh installs chromium and chromium-driver)";
    }
  }
  return "";
}

Browser::Browser(const std::string& log_dir, int width, int height) {
  port_ = free_port();
  driver_.start(kDriver, {"--port=" + std::to_string(port_)}, log_dir + "/chromedriver.log");
  // chromedriver answers /status once it listens.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  for (;;) {
    httplib::Client c("127.0.0.1", port_);
    if (auto r = c.Get("/status"); r && r->status == 200) break;
    if (std::chrono::steady_clock::now() > end) {
      throw WebDriverError("chromedriver did not answer on port " + std::to_string(port_));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Headless without a display; as root chromium needs --no-sandbox; without a GPU, WebGL runs
  // on SwiftShader, which recent chromium enables only when asked.
  const json args = {"--headless=new",
                     "--no-sandbox",
                     "--disable-dev-shm-usage",
                     "--enable-unsafe-swiftshader",
                     "--use-angle=swiftshader",
                     "--ignore-gpu-blocklist",
                     "--no-first-run",
                     "--user-data-dir=" + log_dir + "/chromium-profile",
                     "--window-size=" + std::to_string(width) + "," + std::to_string(height)};
  const json caps = {{"capabilities",
                      {{"alwaysMatch",
                        {{"browserName", "chrome"},
                         {"goog:chromeOptions", {{"binary", kChromium}, {"args", args}}}}}}}};
  const json r = call("POST", "/session", caps);
  session_ = r.value("sessionId", "");
  if (session_.empty()) throw WebDriverError("no session: " + r.dump());
}

Browser::~Browser() {
  if (!session_.empty()) {
    try {
      call("DELETE", "/session/" + session_);
    } catch (const std::exception&) {
      // chromedriver is stopped below either way
    }
  }
  driver_.stop();
}

json Browser::call(const std::string& method, const std::string& path, const json& body) {
  httplib::Client c("127.0.0.1", port_);
  c.set_read_timeout(60, 0);
  httplib::Result r = method == "GET"      ? c.Get(path.c_str())
                      : method == "DELETE" ? c.Delete(path.c_str())
                                           : c.Post(path.c_str(), body.dump(), "application/json");
  if (!r) throw WebDriverError(method + " " + path + ": " + httplib::to_string(r.error()));
  json j = json::parse(r->body, nullptr, false);
  if (j.is_discarded()) throw WebDriverError(method + " " + path + ": not JSON: " + r->body);
  if (r->status != 200) {
    throw WebDriverError(method + " " + path + ": " + std::to_string(r->status) + " " +
                         j["value"].value("message", r->body));
  }
  return j["value"];
}

void Browser::open(const std::string& url) {
  call("POST", "/session/" + session_ + "/url", {{"url", url}});
}

json Browser::eval(const std::string& script) {
  return call("POST", "/session/" + session_ + "/execute/sync",
              {{"script", script}, {"args", json::array()}});
}

bool Browser::wait_for(const std::string& script, std::chrono::milliseconds timeout, json* last) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    json v;
    try {
      v = eval(script);
    } catch (const WebDriverError& e) {
      v = e.what();  // the page may be reloading
    }
    if (last) *last = v;
    if (v.is_boolean() && v.get<bool>()) return true;
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

void Browser::click(double x, double y) {
  const json pointer = {
      {"type", "pointer"},
      {"id", "mouse"},
      {"parameters", {{"pointerType", "mouse"}}},
      {"actions",
       {{{"type", "pointerMove"}, {"x", int(x)}, {"y", int(y)}, {"origin", "viewport"}},
        {{"type", "pointerDown"}, {"button", 0}},
        {{"type", "pointerUp"}, {"button", 0}}}}};
  call("POST", "/session/" + session_ + "/actions", {{"actions", {pointer}}});
}

cv::Mat Browser::screenshot() {
  const std::string png = base64_decode(call("GET", "/session/" + session_ + "/screenshot"));
  return cv::imdecode(std::vector<unsigned char>(png.begin(), png.end()), cv::IMREAD_COLOR);
}

}  // namespace pom::test
