// pom_view in a real browser (Debian's chromium, headless, through chromedriver): beside the node
// graph on the demo scene, the page shows as many objects as the memory holds, the mug with its
// label where the memory has it, a screenshot with the boxes' colours in it; a replayed move
// reaches the page; the owner going away shows "disconnected", and its return (or the view's
// own restart) brings the objects back without a box drawn twice. Apart from the browser: the
// server answers GET only and serves no file outside its folders.
#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graph_fixture.hpp"
#include "webdriver.hpp"

namespace pom::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

int domain_of_this_test() {
  return pom::test::domain_of_this_test({{"ShowsTheMemoryLiveAndFollowsItsOwner", 100},
                                         {"AnswersOnlyGetAndServesNoFileOutsideIt", 101}},
                                        102);
}

//! The status code of a request sent byte for byte (no client normalises the path).
int raw_status(int port, const std::string& request, const std::string& host = "127.0.0.1") {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(std::uint16_t(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  const std::string full = request + "\r\nHost: " + host + "\r\nConnection: close\r\n\r\n";
  ::send(fd, full.data(), full.size(), 0);
  char buf[64] = {};
  const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
  ::close(fd);
  if (n < 12) return -1;
  return std::atoi(buf + 9);  // "HTTP/1.1 200 OK"
}

const ObjectEntry* find_category(const MemorySnapshot& m, const std::string& category) {
  for (const ObjectEntry& e : m.entries) {
    if (e.category == category && e.status == TrackStatus::kConfirmed) return &e;
  }
  return nullptr;
}

//! Share of the scene's pixels (left of the side panel, below the bar) in saturated colours:
//! the boxes; the background, grid, labels and panel are grey. `hues`: 10-degree hue bins that
//! hold at least 0.05 % of the scene.
double box_pixel_share(const cv::Mat& bgr, int* hues) {
  const cv::Rect scene(0, 40, std::max(1, bgr.cols - 320), std::max(1, bgr.rows - 40));
  cv::Mat hsv;
  cv::cvtColor(bgr(scene), hsv, cv::COLOR_BGR2HSV);
  std::vector<int> bins(18, 0);
  int n = 0;
  for (int y = 0; y < hsv.rows; ++y) {
    for (int x = 0; x < hsv.cols; ++x) {
      const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
      if (p[1] > 90 && p[2] > 70) {
        ++n;
        ++bins[std::size_t(p[0] / 10)];  // OpenCV hue: 0..179
      }
    }
  }
  const double area = double(scene.area());
  *hues = int(std::count_if(bins.begin(), bins.end(), [&](int b) { return b > 0.0005 * area; }));
  return n / area;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

std::string js_count_is(std::size_t n) {
  const std::string s = std::to_string(n);
  // Every object drawn once: as many boxes as objects, as many distinct ids.
  return "return pomView.count === " + s + " && pomView.instances === " + s +
         " && new Set(pomView.ids()).size === " + s + ";";
}

//! JS: object `id` is drawn with its centre within `tolerance` of `c` in x and y.
std::string js_near(ObjectId id, const Eigen::Vector3d& c, double tolerance) {
  char s[256];
  std::snprintf(s, sizeof s,
                "const o = pomView.object(%lld); return !!o && Math.abs(o.center[0] - %.6f) < %g "
                "&& Math.abs(o.center[1] - %.6f) < %g;",
                static_cast<long long>(id), c.x(), tolerance, c.y(), tolerance);
  return s;
}

TEST(ViewInBrowser, ShowsTheMemoryLiveAndFollowsItsOwner) {
  if (const std::string missing = browser_missing(); !missing.empty()) GTEST_SKIP() << missing;
  TempDir dir("view");
  const int d = domain_of_this_test();
  Graph graph(d, dir / "owner.db", dir.str());
  const std::vector<std::string> view_args = {"--domain", std::to_string(d), "--store",
                                              graph.db,   "--port-file",     dir / "port"};
  std::vector<std::string> args = view_args;
  args.insert(args.end(), {"--port", "0"});
  Process view(bin("pom_view"), args, dir / "view.log");
  const int port = read_port(dir / "port", 20s);
  ASSERT_GT(port, 0) << read_file(dir / "view.log");

  // The first 40 frames: the mug is still on table A.
  {
    Process replay = graph.replay({"--max-frames", "40"});
    ASSERT_EQ(replay.wait(60s), 0) << read_file(dir / "replay.log");
  }
  const MemorySnapshot before = StoreReader(graph.db).load();
  const ObjectEntry* mug = find_category(before, "mug");
  ASSERT_NE(mug, nullptr);
  const ObjectId mug_id = mug->id;
  const Eigen::Vector3d at_a = mug->box.center();

  Browser browser(dir.str());
  browser.open("http://127.0.0.1:" + std::to_string(port) + "/");
  json last;
  ASSERT_TRUE(browser.wait_for(js_count_is(before.entries.size()), 20s, &last))
      << "the page reports " << browser.eval("return pomView.count;") << " objects, the memory "
      << before.entries.size() << "; " << last << "\n"
      << read_file(dir / "view.log");
  EXPECT_TRUE(browser.eval("return pomView.connected;").get<bool>());
  const std::string id = std::to_string(mug_id);
  const json label = browser.eval("const l = document.querySelector('.label[data-id=\"" + id +
                                  "\"]'); return l ? l.textContent : null;");
  EXPECT_EQ(label, id + " mug");
  json page_mug = browser.eval("return pomView.object(" + id + ");");
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(page_mug["center"][i].get<double>(), at_a[i], 1e-6);
  // Clicking it (where the page draws it) opens its entry and highlights it.
  const json point = browser.eval("return pomView.screenPoint(" + id + ");");
  ASSERT_TRUE(point.is_array()) << point;
  browser.click(point[0].get<double>(), point[1].get<double>());
  ASSERT_TRUE(
      browser.wait_for("const h = document.querySelector('#entry h3'); return !!h && "
                       "h.textContent === '" +
                           id + " mug';",
                       5s, &last))
      << last;
  EXPECT_NE(browser.eval("return document.getElementById('entry').textContent;")
                .get<std::string>()
                .find("STATE"),
            std::string::npos);
  EXPECT_TRUE(browser.eval("return document.querySelector('.label.selected') !== null;"));
  // The filters: a category keeps its boxes and rows only; a search by id finds one.
  std::size_t mugs = 0;
  for (const ObjectEntry& e : before.entries) mugs += e.category == "mug";
  const auto set_filter = [&](const std::string& element, const std::string& value) {
    browser.eval("const e = document.getElementById('" + element + "'); e.value = '" + value +
                 "'; e.dispatchEvent(new Event('input')); return true;");
  };
  set_filter("f-category", "mug");
  EXPECT_TRUE(browser.wait_for(
      "return pomView.instances === " + std::to_string(mugs) +
          " && document.querySelectorAll('#list li').length === " + std::to_string(mugs) + ";",
      5s, &last))
      << last;
  set_filter("f-category", "");
  set_filter("search", id);
  EXPECT_TRUE(
      browser.wait_for("const li = document.querySelectorAll('#list li'); return "
                       "pomView.instances === 1 && li.length === 1 && li[0].dataset.id "
                       "=== '" +
                           id + "';",
                       5s, &last))
      << last;
  set_filter("search", "");
  // The trajectory and the latest keyframe came from the frame records.
  EXPECT_EQ(browser.eval("return pomView.trajectoryLength;"), 40);
  EXPECT_FALSE(browser.eval("return pomView.keyframeFrame;").is_null());

  // The screenshot is not blank: the boxes' colours cover part of the scene, in several hues.
  browser.eval("pomView.select(null); return true;");
  std::this_thread::sleep_for(300ms);
  const cv::Mat shot = browser.screenshot();
  ASSERT_FALSE(shot.empty());
  int hues = 0;
  const double share = box_pixel_share(shot, &hues);
  EXPECT_GT(share, 0.01) << "saturated pixels: " << share;
  EXPECT_GE(hues, 3);
  if (const char* out = std::getenv("POM_VIEW_SCREENSHOT")) cv::imwrite(out, shot);
  cv::imwrite(dir / "view.png", shot);
  std::printf("screenshot: %.1f %% of the scene in box colours, %d hues\n", 100 * share, hues);

  // The move: the rest of the scene (the first 40 frames again are duplicates).
  const std::size_t latencies_before =
      browser.eval("return pomView.latencies.length;").get<std::size_t>();
  {
    Process replay = graph.replay();
    ASSERT_EQ(replay.wait(60s), 0) << read_file(dir / "replay.log");
  }
  const MemorySnapshot after = StoreReader(graph.db).load();
  const ObjectEntry* moved = nullptr;
  for (const ObjectEntry& e : after.entries) moved = e.id == mug_id ? &e : moved;
  ASSERT_NE(moved, nullptr);
  const Eigen::Vector3d at_b = moved->box.center();
  ASSERT_GT((at_b - at_a).norm(), 1.0) << "the memory did not move the mug";
  EXPECT_TRUE(browser.wait_for(js_near(mug_id, at_b, 1e-4), 5s))
      << browser.eval("return pomView.object(" + id + ");");
  ASSERT_TRUE(browser.wait_for(js_count_is(after.entries.size()), 5s));
  const std::vector<double> latencies =
      browser.eval("return pomView.latencies.slice(" + std::to_string(latencies_before) + ");")
          .get<std::vector<double>>();
  EXPECT_FALSE(latencies.empty());
  std::printf("owner publication -> page: %zu entries, p50 %.1f ms, p99 %.1f ms, max %.1f ms\n",
              latencies.size(), percentile(latencies, 0.5), percentile(latencies, 0.99),
              percentile(latencies, 1.0));

  // The owner goes away: the page says so. It comes back (reloading its store): the same
  // objects, each drawn once.
  graph.owner.stop();
  EXPECT_TRUE(
      browser.wait_for("return !pomView.ownerAlive && "
                       "document.getElementById('status').textContent.startsWith('disconnected');",
                       10s, &last))
      << last;
  graph.start_owner();
  EXPECT_TRUE(browser.wait_for("return pomView.connected;", 15s));
  EXPECT_TRUE(browser.wait_for(js_count_is(after.entries.size()), 10s, &last))
      << browser.eval("return [pomView.count, pomView.instances];");

  // The view itself goes away and comes back on its port: the page reconnects by itself.
  view.stop();
  EXPECT_TRUE(
      browser.wait_for("return !pomView.streamOpen && "
                       "document.getElementById('status').textContent === 'disconnected';",
                       10s, &last))
      << last;
  args = view_args;
  args.insert(args.end(), {"--port", std::to_string(port)});
  view.start(bin("pom_view"), args, dir / "view.log");
  EXPECT_TRUE(browser.wait_for("return pomView.connected && pomView.snapshots >= 2;", 15s, &last))
      << last << read_file(dir / "view.log");
  EXPECT_TRUE(browser.wait_for(js_count_is(after.entries.size()), 10s, &last))
      << browser.eval("return [pomView.count, pomView.instances];");
  const json again = browser.eval("return pomView.object(" + id + ");");
  EXPECT_NEAR(again["center"][0].get<double>(), at_b.x(), 1e-4);

  // The time slider: at a stamp before the move the history has the mug on table A.
  const json timeline = browser.eval("return pomView.timeline;");
  ASSERT_GT(timeline["last"].get<std::int64_t>(), timeline["first"].get<std::int64_t>());
  const std::int64_t early = before.frames.back().stamp;
  browser.eval("pomView.showAt(" + std::to_string(early) + "); return true;");
  // History boxes are recorded in steps of 5 cm (HistoryConfig::box_step_m).
  EXPECT_TRUE(browser.wait_for(
      "if (pomView.historyAt === null) return false; " + js_near(mug_id, at_a, 0.06), 5s))
      << browser.eval("return pomView.object(" + id + ");");
  browser.eval("pomView.goLive(); return true;");
  EXPECT_TRUE(browser.wait_for(js_count_is(after.entries.size()), 5s));
}

TEST(ViewServer, AnswersOnlyGetAndServesNoFileOutsideIt) {
  TempDir dir("view_http");
  // An asset folder of the test's own, with a symlink that leads out of it.
  namespace fs = std::filesystem;
  const fs::path assets = dir.path / "assets";
  fs::create_directories(assets);
  std::ofstream(assets / "index.html") << "<html>the view</html>";
  std::ofstream(dir.path / "secret.txt") << "secret";
  fs::create_symlink(dir.path / "secret.txt", assets / "link.txt");
  Process view(bin("pom_view"),
               {"--domain", std::to_string(domain_of_this_test()), "--port", "0", "--port-file",
                dir / "port", "--assets", assets.string()},
               dir / "view.log");
  const int port = read_port(dir / "port", 20s);
  ASSERT_GT(port, 0) << read_file(dir / "view.log");
  EXPECT_EQ(raw_status(port, "GET / HTTP/1.1"), 200);
  EXPECT_EQ(raw_status(port, "GET /assets/index.html HTTP/1.1"), 200);
  EXPECT_EQ(raw_status(port, "GET /three/build/three.module.js HTTP/1.1"), 200);
  EXPECT_EQ(raw_status(port, "GET /api/snapshot HTTP/1.1"), 200);
  EXPECT_EQ(raw_status(port, "GET /api/health HTTP/1.1"), 200);
  // Path traversal, plain, encoded, doubly encoded, through a symlink, absolute.
  for (const char* path :
       {"/assets/../secret.txt", "/assets/%2e%2e/secret.txt", "/assets/..%2fsecret.txt",
        "/assets/%252e%252e/secret.txt", "/assets/link.txt", "/assets//etc/passwd",
        "/three/../../../../etc/passwd", "/three/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
        "/../../etc/passwd", "/assets/", "/etc/passwd"}) {
    EXPECT_EQ(raw_status(port, std::string("GET ") + path + " HTTP/1.1"), 404) << path;
  }
  for (const char* method : {"POST", "PUT", "DELETE", "PATCH", "HEAD", "OPTIONS"}) {
    EXPECT_EQ(raw_status(port, std::string(method) + " /api/snapshot HTTP/1.1"), 405) << method;
  }
  EXPECT_EQ(raw_status(port, "GET /api/at?stamp=12abc HTTP/1.1"), 400);
  // Another site's name pointed at 127.0.0.1 (DNS rebinding) gets nothing; loopback names do.
  EXPECT_EQ(raw_status(port, "GET /api/snapshot HTTP/1.1", "evil.example:" + std::to_string(port)),
            403);
  EXPECT_EQ(raw_status(port, "GET /api/snapshot HTTP/1.1", "localhost:" + std::to_string(port)),
            200);
  EXPECT_EQ(raw_status(port, "GET /api/keyframe.jpg HTTP/1.1"), 404);  // none yet
  EXPECT_TRUE(view.running());
}

}  // namespace
}  // namespace pom::test
