#pragma once
// File names and exact CSV headers of a dataset folder (docs/DATASET.md). The header line is
// part of the format: the reader rejects any other header (it carries the units).
namespace raillomer::io::dataset {

inline constexpr const char* kCalibrationFile = "calibration.yaml";
inline constexpr const char* kImuFile = "imu.csv";
inline constexpr const char* kOdometerFile = "odometer.csv";
inline constexpr const char* kGnssFile = "gnss.csv";
inline constexpr const char* kGroundTruthTumFile = "groundtruth.tum";
inline constexpr const char* kGroundTruthStatesFile = "groundtruth_states.csv";
// LiDAR frames (lidar/<t_ns>.pcd) and camera images (images/<t_ns>.png), listed by the index
// files lidar.csv and images.csv. Optional: a dataset without the index files has no LiDAR or
// camera (datasets written before they existed).
inline constexpr const char* kLidarDir = "lidar";
inline constexpr const char* kImagesDir = "images";
inline constexpr const char* kLidarIndexFile = "lidar.csv";
inline constexpr const char* kImagesIndexFile = "images.csv";
inline constexpr const char* kLidarFileExtension = ".pcd";
inline constexpr const char* kImageFileExtension = ".png";

inline constexpr const char* kImuHeader =
    "t_ns,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2";
inline constexpr const char* kOdometerHeader = "t_ns,speed_m_s";
inline constexpr const char* kGnssHeader =
    "t_ns,lat_deg,lon_deg,height_m,cov_ee_m2,cov_en_m2,cov_eu_m2,cov_nn_m2,cov_nu_m2,cov_uu_m2";
inline constexpr const char* kGroundTruthStatesHeader =
    "t_ns,p_x_m,p_y_m,p_z_m,q_x,q_y,q_z,q_w,v_x_m_s,v_y_m_s,v_z_m_s,"
    "ba_x_m_s2,ba_y_m_s2,ba_z_m_s2,bg_x_rad_s,bg_y_rad_s,bg_z_rad_s,odom_scale";
inline constexpr const char* kLidarIndexHeader = "t_ns,duration_ns,points,file";
inline constexpr const char* kImagesIndexHeader = "t_ns,width,height,file";
inline constexpr const char* kGroundTruthTumHeader = "# t_s x_m y_m z_m qx qy qz qw";

}  // namespace raillomer::io::dataset
