<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>amphibious_planner</name>
  <version>0.1.0</version>
  <description>
    Motion planning for an amphibious robot fish that crawls on land and swims under water:
    an improved artificial potential field (virtual goals, constant near-goal attraction,
    near-goal repulsion fading) fused with a dynamic window planner under per-medium
    dynamic limits (Yang et al., Applied Sciences 2021).
  </description>
  <maintainer email="maintainers@users.noreply.amphibiousplanner.example">amphibious_planner developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- ros2 launch amphibious_planner robot.launch.py / sim.launch.py (bringup needs neither) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- compiles the planner's per-cycle kernels; without it they run in numpy, slower -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- matplotlib draws the offline tools' plots only (simulate and bringup with a plot, paper,
       bench); the nodes never import it.  Skip it on a robot with
       AMPHIBIOUS_PLANNER_TOOLS=off rosdep install ... -->
  <exec_depend condition="$AMPHIBIOUS_PLANNER_TOOLS != off">python3-matplotlib</exec_depend>
  <!-- MuJoCo is the physics plant of fish_sim's robot profile only; the planner, the detector
       and the dynamics server never import it.  rosdep takes it from pip (Noble:
       PIP_BREAK_SYSTEM_PACKAGES=1); on a robot's companion computer skip it with
       AMPHIBIOUS_PLANNER_SIM=off rosdep install ... -->
  <exec_depend condition="$AMPHIBIOUS_PLANNER_SIM != off">python3-mujoco-pip</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mujoco-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
