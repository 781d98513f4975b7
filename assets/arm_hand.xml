<!--
  reflex-envs arm-hand: a 7-DoF arm with Kinova Gen3-like link offsets and an 8-DoF two-finger hand
  with the dimensions of the paper's platform, from primitive geometry only.

  Frames: world z up; the arm base sits at the origin. The palm frame has x along the approach
  direction (fingers extend along +x when straight), y across the fingers (finger 1 at y = +56.5 mm,
  finger 2 at y = -56.5 mm) and z = x cross y. Each fingertip site sits at the centre of the 10 mm
  tactile sphere with its z axis pointing to the inner (pinching) side; the reference contact
  point of the paper's Fig. 4 is the site "fingertipN_ref" at 10 mm along that z axis.

  Single source of truth for the robot's numbers: joint ranges (rad) and damping here (the
  actuators' integrated targets are limited to the joint ranges when the scene is built), effort
  limits as actuator forceranges (N m), joint velocity limits (rad/s) as <custom> numerics named
  "velocity_limit/<joint>", PD gains on the intvelocity actuators (kp in N m/rad, kv in N m s/rad).
-->
<mujoco model="reflex_arm_hand">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="robot">
      <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.02 0.0001" rgba="0.55 0.57 0.62 1"/>
      <joint damping="0.5" armature="0.01"/>
      <default class="arm_large">
        <joint damping="2.0" armature="0.3"/>
        <intvelocity kp="2500" kv="40" forcerange="-39 39"/>
      </default>
      <default class="arm_small">
        <joint damping="1.0" armature="0.1"/>
        <intvelocity kp="800" kv="10" forcerange="-9 9"/>
      </default>
      <default class="finger">
        <joint damping="0.05" armature="0.002"/>
        <geom rgba="0.25 0.26 0.3 1"/>
        <intvelocity kp="40" kv="0.4" forcerange="-4 4"/>
      </default>
      <default class="fingertip">
        <!-- Tactile fingertip: the grasp contact. Elliptic cone, torsional and rolling friction. -->
        <geom type="sphere" size="0.01" condim="6" friction="1.0 0.02 0.0001" priority="1"
              solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.95 0.8 0.2 1"/>
      </default>
    </default>
  </default>

  <custom>
    <numeric name="velocity_limit/joint1" data="1.39"/>
    <numeric name="velocity_limit/joint2" data="1.39"/>
    <numeric name="velocity_limit/joint3" data="1.39"/>
    <numeric name="velocity_limit/joint4" data="1.39"/>
    <numeric name="velocity_limit/joint5" data="1.22"/>
    <numeric name="velocity_limit/joint6" data="1.22"/>
    <numeric name="velocity_limit/joint7" data="1.22"/>
    <numeric name="velocity_limit/finger1_splay" data="6.0"/>
    <numeric name="velocity_limit/finger1_mcp" data="8.0"/>
    <numeric name="velocity_limit/finger1_pip" data="8.0"/>
    <numeric name="velocity_limit/finger1_dip" data="8.0"/>
    <numeric name="velocity_limit/finger2_splay" data="6.0"/>
    <numeric name="velocity_limit/finger2_mcp" data="8.0"/>
    <numeric name="velocity_limit/finger2_pip" data="8.0"/>
    <numeric name="velocity_limit/finger2_dip" data="8.0"/>
  </custom>

  <worldbody>
    <body name="base" childclass="robot" gravcomp="1">
      <geom name="base_geom" type="cylinder" size="0.06 0.04" pos="0 0 0.04" mass="1.7"/>
      <body name="link1" pos="0 0 0.156" gravcomp="1">
        <joint name="joint1" class="arm_large" axis="0 0 1" range="-3.14159 3.14159"/>
        <geom name="link1_geom" type="capsule" fromto="0 0 -0.05 0 0 0.128" size="0.048" mass="1.38"/>
        <body name="link2" pos="0 0 0.128" gravcomp="1">
          <joint name="joint2" class="arm_large" axis="0 1 0" range="-2.41 2.41"/>
          <geom name="link2_geom" type="capsule" fromto="0 0 0 0 0 0.21" size="0.046" mass="1.16"/>
          <body name="link3" pos="0 0 0.21" gravcomp="1">
            <joint name="joint3" class="arm_large" axis="0 0 1" range="-3.14159 3.14159"/>
            <geom name="link3_geom" type="capsule" fromto="0 0 0 0 0 0.21" size="0.044" mass="1.16"/>
            <body name="link4" pos="0 0 0.21" gravcomp="1">
              <joint name="joint4" class="arm_large" axis="0 1 0" range="-2.66 2.66"/>
              <geom name="link4_geom" type="capsule" fromto="0 0 0 0 0 0.208" size="0.042" mass="0.93"/>
              <body name="link5" pos="0 0 0.208" gravcomp="1">
                <joint name="joint5" class="arm_small" axis="0 0 1" range="-3.14159 3.14159"/>
                <geom name="link5_geom" type="capsule" fromto="0 0 0 0 0 0.106" size="0.036" mass="0.68"/>
                <body name="link6" pos="0 0 0.106" gravcomp="1">
                  <joint name="joint6" class="arm_small" axis="0 1 0" range="-2.23 2.23"/>
                  <geom name="link6_geom" type="capsule" fromto="0 0 0 0 0 0.106" size="0.036" mass="0.68"/>
                  <body name="link7" pos="0 0 0.106" gravcomp="1">
                    <joint name="joint7" class="arm_small" axis="0 0 1" range="-3.14159 3.14159"/>
                    <geom name="link7_geom" type="cylinder" fromto="0 0 0 0 0 0.06" size="0.035" mass="0.36"/>
                    <!-- Palm: x along the tool axis (link7 z), y along link7 y. -->
                    <body name="palm" pos="0 0 0.06" quat="0.70710678 0 -0.70710678 0" gravcomp="1">
                      <site name="palm_site" pos="0 0 0" size="0.005"/>
                      <geom name="palm_geom" type="box" pos="0.0485 0 0" size="0.0485 0.072 0.03" mass="0.5"/>

                      <body name="finger1_base" pos="0.097 0.0565 0" gravcomp="1">
                        <joint name="finger1_splay" class="finger" axis="0 1 0" range="-1 1"/>
                        <geom name="finger1_base_geom" class="finger" type="capsule" fromto="0 0 0 0.0185 0 0" size="0.011" mass="0.03"/>
                        <body name="finger1_proximal" pos="0.0185 0 0" gravcomp="1">
                          <joint name="finger1_mcp" class="finger" axis="0 0 -1" range="-1.5708 1.5708"/>
                          <geom name="finger1_proximal_geom" class="finger" type="capsule" fromto="0 0 0 0.05 0 0" size="0.009" mass="0.04"/>
                          <body name="finger1_middle" pos="0.05 0 0" gravcomp="1">
                            <joint name="finger1_pip" class="finger" axis="0 0 -1" range="-1.5708 1.5708"/>
                            <geom name="finger1_middle_geom" class="finger" type="capsule" fromto="0 0 0 0.04 0 0" size="0.009" mass="0.03"/>
                            <body name="finger1_distal" pos="0.04 0 0" gravcomp="1">
                              <joint name="finger1_dip" class="finger" axis="0 0 -1" range="-1.5708 1.5708"/>
                              <geom name="finger1_distal_geom" class="finger" type="capsule" fromto="0 0 0 0.016 0 0" size="0.008" mass="0.015"/>
                              <geom name="fingertip1" class="fingertip" pos="0.0325 0 0" mass="0.02"/>
                              <site name="fingertip1" pos="0.0325 0 0" quat="0.70710678 0.70710678 0 0" size="0.002"/>
                              <site name="fingertip1_ref" pos="0.0325 -0.01 0" size="0.0015" rgba="0 1 0 1"/>
                            </body>
                          </body>
                        </body>
                      </body>

                      <body name="finger2_base" pos="0.097 -0.0565 0" gravcomp="1">
                        <joint name="finger2_splay" class="finger" axis="0 1 0" range="-1 1"/>
                        <geom name="finger2_base_geom" class="finger" type="capsule" fromto="0 0 0 0.0185 0 0" size="0.011" mass="0.03"/>
                        <body name="finger2_proximal" pos="0.0185 0 0" gravcomp="1">
                          <joint name="finger2_mcp" class="finger" axis="0 0 1" range="-1.5708 1.5708"/>
                          <geom name="finger2_proximal_geom" class="finger" type="capsule" fromto="0 0 0 0.05 0 0" size="0.009" mass="0.04"/>
                          <body name="finger2_middle" pos="0.05 0 0" gravcomp="1">
                            <joint name="finger2_pip" class="finger" axis="0 0 1" range="-1.5708 1.5708"/>
                            <geom name="finger2_middle_geom" class="finger" type="capsule" fromto="0 0 0 0.04 0 0" size="0.009" mass="0.03"/>
                            <body name="finger2_distal" pos="0.04 0 0" gravcomp="1">
                              <joint name="finger2_dip" class="finger" axis="0 0 1" range="-1.5708 1.5708"/>
                              <geom name="finger2_distal_geom" class="finger" type="capsule" fromto="0 0 0 0.016 0 0" size="0.008" mass="0.015"/>
                              <geom name="fingertip2" class="fingertip" pos="0.0325 0 0" mass="0.02"/>
                              <site name="fingertip2" pos="0.0325 0 0" quat="0.70710678 -0.70710678 0 0" size="0.002"/>
                              <site name="fingertip2_ref" pos="0.0325 0.01 0" size="0.0015" rgba="0 1 0 1"/>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- Self-collisions that matter physically (robot geoms do not collide with each other by
         default): the two fingertips, and each fingertip with the palm. -->
    <pair geom1="fingertip1" geom2="fingertip2" condim="3"/>
    <pair geom1="fingertip1" geom2="palm_geom" condim="3"/>
    <pair geom1="fingertip2" geom2="palm_geom" condim="3"/>
  </contact>

  <actuator>
    <intvelocity name="joint1" joint="joint1" class="arm_large"/>
    <intvelocity name="joint2" joint="joint2" class="arm_large"/>
    <intvelocity name="joint3" joint="joint3" class="arm_large"/>
    <intvelocity name="joint4" joint="joint4" class="arm_large"/>
    <intvelocity name="joint5" joint="joint5" class="arm_small"/>
    <intvelocity name="joint6" joint="joint6" class="arm_small"/>
    <intvelocity name="joint7" joint="joint7" class="arm_small"/>
    <intvelocity name="finger1_splay" joint="finger1_splay" class="finger"/>
    <intvelocity name="finger1_mcp" joint="finger1_mcp" class="finger"/>
    <intvelocity name="finger1_pip" joint="finger1_pip" class="finger"/>
    <intvelocity name="finger1_dip" joint="finger1_dip" class="finger"/>
    <intvelocity name="finger2_splay" joint="finger2_splay" class="finger"/>
    <intvelocity name="finger2_mcp" joint="finger2_mcp" class="finger"/>
    <intvelocity name="finger2_pip" joint="finger2_pip" class="finger"/>
    <intvelocity name="finger2_dip" joint="finger2_dip" class="finger"/>
  </actuator>
</mujoco>
