# Module objects: oriented boxes of object points for open-set detection
# (docs/detection.md): outlier rule, PCA and minimum-volume boxes.
vggt_slam_add_library(objects
  SOURCES box.cc
  PUBLIC_DEPS vggt_slam::util Eigen3::Eigen
  PRIVATE_DEPS Qhull::qhull_r)

vggt_slam_add_test(objects_box_test SOURCES box_test.cc
  DEPS vggt_slam::objects LABELS unit)
