// The public pose-file reader: the strict CSV reader of csv.hpp behind a stable type.
#include "convmotion/convmotion.hpp"
#include "io/csv.hpp"

namespace convmotion {

PoseFile read_pose_file(const std::string& path, int width, int every) {
  if (every < 1) throw Error("read_pose_file: every must be >= 1, got " + std::to_string(every));
  if (width < -1 || width == 0) throw Error("read_pose_file: width must be -1 or >= 1, got " + std::to_string(width));
  const PoseTable t = read_pose_csv(path, width);
  PoseFile f;
  f.width = t.cols;
  for (int r = 0; r < t.rows; r += every) {
    f.values.insert(f.values.end(), t.values.begin() + static_cast<ptrdiff_t>(r) * t.cols,
                    t.values.begin() + static_cast<ptrdiff_t>(r + 1) * t.cols);
    f.lines.push_back(t.line[static_cast<size_t>(r)]);
    ++f.frames;
  }
  return f;
}

}  // namespace convmotion
