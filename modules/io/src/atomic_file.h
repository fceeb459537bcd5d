#pragma once
// Internal: the atomic write shared by every writer of the io module (clouds, meshes, pictures).
#include <functional>
#include <string>

namespace pss {
namespace io {
namespace detail {

/** \brief 'path', for messages. */
std::string quoted(const std::string& path);

/** \brief Writes \a path completely or not at all.
 *
 *  Checks that the directory exists and that \a path is not a directory, creates a temporary
 *  file beside the target (the mode of a file being replaced, else 0666 minus the umask), lets
 *  \a write fill it, fsyncs it, renames it over \a path and fsyncs the directory (best effort).
 *  \a write gets the temporary path and returns "" on success or why it failed; it may also
 *  throw. On any failure the temporary file is removed and pss::IOError names \a fn, \a path
 *  and the reason; an existing file at \a path is left untouched. */
void writeAtomically(const std::string& fn, const std::string& path,
                     const std::function<std::string(const std::string& tmp)>& write);

}  // namespace detail
}  // namespace io
}  // namespace pss
