# Tests of factors/: one file per unit, all linked against splam::factors.
foreach(unit angle se2 noise relative_pose_factor pose_prior_factor
             landmark_factors gaussian_prior_factor motion_model robust_loss
             uav_camera)
  splam_add_test(factors_${unit}_test
    SOURCES ${unit}_test.cc
    LIBS splam::factors)
endforeach()

# Ceres' EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD is built on gmock matchers.
splam_add_test(factors_manifold_test
  SOURCES manifold_test.cc
  LIBS splam::factors GTest::gmock)
