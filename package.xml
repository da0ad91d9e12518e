<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hybrid_planner_ros</name>
  <version>0.1.0</version>
  <description>Hybrid sampling-based trajectory planner with game-theoretic guidance for autonomous racing: track server, opponent prediction, IRP inference, sampling planner, simulator, recorder and player nodes.</description>
  <maintainer email="maintainers@hybrid-planner-ros.org">hybrid_planner_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>diagnostic_msgs</depend>
  <depend>lifecycle_msgs</depend>
  <!-- ackermann_msgs and tf2_msgs: the installed ones where a workspace has them, else built by setup from msg_defs/compat/ -->
  <depend>ackermann_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>hybrid_planner_msgs</depend>

  <!-- Python libraries: rosdep keys where rosdistro has one (python3-X, or python3-X-pip), else the
       pip-style key that requirements.txt installs (python3-osqp-pip, python3-mcap-pip: not in rosdistro;
       rosdep install with those two as skip-keys, then pip install -r requirements.txt).
       test/test_packaging.py checks that every import of the package and the tests is declared here and in setup.py. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-osqp-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <!-- ray: optional at run time (--ray on the batch commands), a test dependency (test/test_batch.py). -->
  <test_depend>python3-ray-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
