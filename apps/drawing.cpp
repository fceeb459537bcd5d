// Drawing helpers of the tools (apps/drawing.h).
#include "drawing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pss {
namespace tools {
namespace {
const double kCoolWarm[3][3] = {{0.230, 0.299, 0.754}, {0.865, 0.865, 0.865}, {0.706, 0.016, 0.150}};
}  // namespace

void coolWarm(double u, double rgb[3]) {
  u = std::clamp(u, 0.0, 1.0);
  const int k = u < 0.5 ? 0 : 1;
  const double f = u < 0.5 ? 2 * u : 2 * u - 1;
  for (int c = 0; c < 3; ++c) rgb[c] = (1 - f) * kCoolWarm[k][c] + f * kCoolWarm[k + 1][c];
}

std::string coolWarmDescription() {
  char b[160];
  std::snprintf(b, sizeof b, "cool-warm, linear in RGB: low (%.3f %.3f %.3f), middle (%.3f %.3f %.3f), high (%.3f %.3f %.3f)",
                kCoolWarm[0][0], kCoolWarm[0][1], kCoolWarm[0][2], kCoolWarm[1][0], kCoolWarm[1][1], kCoolWarm[1][2],
                kCoolWarm[2][0], kCoolWarm[2][1], kCoolWarm[2][2]);
  return b;
}

const unsigned char* glyph(char ch) {
  static const unsigned char digits[10][5] = {{7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7},
                                              {5, 5, 7, 1, 1}, {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1},
                                              {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7}};
  // Capitals a-z in 3 x 5 ('e' is also the exponent of a number).
  static const unsigned char letters[26][5] = {
      {2, 5, 7, 5, 5}, {6, 5, 6, 5, 6}, {3, 4, 4, 4, 3}, {6, 5, 5, 5, 6}, {7, 4, 7, 4, 7}, {7, 4, 6, 4, 4},
      {3, 4, 5, 5, 3}, {5, 5, 7, 5, 5}, {7, 2, 2, 2, 7}, {1, 1, 1, 5, 2}, {5, 5, 6, 5, 5}, {4, 4, 4, 4, 7},
      {5, 7, 7, 5, 5}, {6, 5, 5, 5, 5}, {2, 5, 5, 5, 2}, {6, 5, 6, 4, 4}, {2, 5, 5, 6, 3}, {6, 5, 6, 5, 5},
      {3, 4, 2, 1, 6}, {7, 2, 2, 2, 2}, {5, 5, 5, 5, 7}, {5, 5, 5, 5, 2}, {5, 5, 7, 7, 5}, {5, 5, 2, 5, 5},
      {5, 5, 2, 2, 2}, {7, 1, 2, 4, 7}};
  static const unsigned char dot[5] = {0, 0, 0, 0, 2}, minus[5] = {0, 0, 7, 0, 0}, plus[5] = {0, 2, 7, 2, 0},
                             open[5] = {1, 2, 2, 2, 1}, close[5] = {4, 2, 2, 2, 4}, colon[5] = {0, 2, 0, 2, 0},
                             slash[5] = {1, 1, 2, 4, 4}, percent[5] = {5, 1, 2, 4, 5}, equal[5] = {0, 7, 0, 7, 0},
                             underscore[5] = {0, 0, 0, 0, 7}, blank[5] = {0, 0, 0, 0, 0};
  if (ch >= '0' && ch <= '9') return digits[ch - '0'];
  if (ch >= 'a' && ch <= 'z') return letters[ch - 'a'];
  if (ch >= 'A' && ch <= 'Z') return letters[ch - 'A'];
  switch (ch) {
    case '.': return dot;
    case '-': return minus;
    case '+': return plus;
    case '(': return open;
    case ')': return close;
    case ':': return colon;
    case '/': return slash;
    case '%': return percent;
    case '=': return equal;
    case '_': return underscore;
    default: return blank;
  }
}

int textWidth(const std::string& text, int scale) {
  return text.empty() ? 0 : static_cast<int>(text.size()) * 4 * scale - scale;
}

void drawText(pss::io::RgbImage& image, int x, int y, const std::string& text, int scale, const unsigned char rgb[3]) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    const unsigned char* g = glyph(text[k]);
    const int x0 = x + static_cast<int>(k) * 4 * scale;
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 3; ++c)
        if (g[r] & (4 >> c))
          for (int dy = 0; dy < scale; ++dy)
            for (int dx = 0; dx < scale; ++dx) {
              const int px = x0 + c * scale + dx, py = y + r * scale + dy;
              if (px >= 0 && px < image.width && py >= 0 && py < image.height) std::copy(rgb, rgb + 3, image.pixel(px, py));
            }
  }
}

std::string shortNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

void fillRect(pss::io::RgbImage& image, int x0, int y0, int x1, int y1, const unsigned char rgb[3]) {
  x0 = std::max(x0, 0), y0 = std::max(y0, 0), x1 = std::min(x1, image.width), y1 = std::min(y1, image.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) std::copy(rgb, rgb + 3, image.pixel(x, y));
}

}  // namespace tools
}  // namespace pss
