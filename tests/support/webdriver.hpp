#pragma once
// A real browser for tests and benchmarks: Debian's chromium, headless, driven through
// chromedriver's WebDriver HTTP API (W3C) with cpp-httplib and nlohmann-json. No display is
// needed; without a GPU chromium renders WebGL with SwiftShader (on the CPU).
//
//   Browser b(dir);                       // starts chromedriver and a headless session
//   b.open("http://127.0.0.1:8780/");
//   json n = b.eval("return window.pomView.count;");
//   cv::Mat png = b.screenshot();

#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>

#include "process.hpp"

namespace pom::test {

//! Why a browser cannot be run here ("" when chromium and chromedriver are installed).
std::string browser_missing();

class WebDriverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Browser {
 public:
  //! Starts chromedriver (log in `log_dir`/chromedriver.log) and one headless chromium session
  //! of `width` x `height`. Throws WebDriverError naming what failed.
  explicit Browser(const std::string& log_dir, int width = 1280, int height = 800);
  ~Browser();  //!< ends the session and chromedriver
  Browser(const Browser&) = delete;
  Browser& operator=(const Browser&) = delete;

  void open(const std::string& url);
  //! Runs `script` (a function body: `return ...;`) in the page; its value as JSON.
  nlohmann::json eval(const std::string& script);
  //! Evaluates `script` until it returns true or `timeout` passes; the last value it returned.
  bool wait_for(const std::string& script, std::chrono::milliseconds timeout,
                nlohmann::json* last = nullptr);
  //! A left click of the mouse at (x, y), page pixels of the viewport.
  void click(double x, double y);
  //! The viewport as a BGR image.
  cv::Mat screenshot();

 private:
  nlohmann::json call(const std::string& method, const std::string& path,
                      const nlohmann::json& body = nullptr);
  Process driver_;
  int port_ = 0;
  std::string session_;
};

}  // namespace pom::test
