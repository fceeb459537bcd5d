#pragma once
// Small drawing helpers of the tools that write pictures (app layer only): the cool-warm colour
// map, a 3 x 5 pixel font (digits, the characters of a number and lower-case letters, drawn
// in upper case) and short number labels. Used by pss_render (colour bar) and pss_distance
// (histogram, coloured points). Bodies: drawing.cpp (library pss_tools).
#include <pss/io/image_io.h>

#include <string>

namespace pss {
namespace tools {

/** Blue (low) - grey - red (high), linear in RGB between three stops (Moreland's cool-warm
 *  end points). \a u in [0, 1] (clamped). */
void coolWarm(double u, double rgb[3]);

/** The stops of coolWarm, for describing the map ("0.230 0.299 0.754, ..."). */
std::string coolWarmDescription();

/** The 3 x 5 glyph of \a ch (rows top down, 3 bits each, high bit left); blank when the font
 *  has no such character. Digits, . - + e, a-z (as capitals) and a few signs: ( ) : / % = _ */
const unsigned char* glyph(char ch);

/** Width in pixels of \a text drawn at \a scale (4 x scale per character, less the last gap). */
int textWidth(const std::string& text, int scale);

/** Draws \a text at (x, y) (top left) with glyphs scaled by \a scale, clipped to the image. */
void drawText(pss::io::RgbImage& image, int x, int y, const std::string& text, int scale, const unsigned char rgb[3]);

/** \a v with 3 significant digits ("%.3g"). */
std::string shortNumber(double v);

/** Fills the rectangle [x0, x1) x [y0, y1), clipped to the image. */
void fillRect(pss::io::RgbImage& image, int x0, int y0, int x1, int y1, const unsigned char rgb[3]);

}  // namespace tools
}  // namespace pss
