locoman_add_module(core SOURCES core/error.cpp core/strings.cpp)

locoman_add_module(model
  SOURCES model/robot_model.cpp model/robot_dynamics.cpp model/home_posture.cpp model/urdf_check.cpp
  PUBLIC_DEPS locoman::core Eigen3::Eigen
  PRIVATE_DEPS dart dart-utils-urdf NLopt::nlopt PkgConfig::TINYXML2)

locoman_add_module(io
  SOURCES io/yaml_reader.cpp io/robot_config.cpp
  PUBLIC_DEPS locoman::model
  PRIVATE_DEPS yaml-cpp)

add_subdirectory(apps)
