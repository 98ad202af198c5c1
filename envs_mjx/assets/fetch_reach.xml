<!--
  Fetch arm for the multi-goal reach envs (envs_mjx/fetch.py), written for MJX speed.

  Derived from gymnasium-robotics 1.4.2 `envs/assets/fetch/{robot,shared,reach}.xml`
  (Farama Foundation, MIT licence): kinematic chain, body positions and quaternions, inertials,
  joint axes, ranges, damping, armature, the table and the mocap weld are copied from there. The
  Fetch meshes (fetch_description, CC BY-NC-SA 4.0) are NOT used: every geom is a primitive.

  Differences from FetchReach, chosen to keep robot0:grip on the same trajectory:
  - The mobile base is fixed at its FetchReach setup pose (slides 0.4049, 0.48, 0; their damping
    1e11 holds it there anyway): base_link is baked in at (0.6918, 0.7441, 0).
  - The torso lift slide is kept: FetchReach starts it at 0, below its 0.0386 lower limit, so the
    limit pushes it up against damping 1e7 by ~6 mm over an episode; freezing it moved the grip
    ~5 mm over 50 steps. (Its speed here is ~25% higher: the base no longer gives way.)
  - Head pan/tilt joints are removed; the head links stay as jointless bodies so the torso carries
    the same mass. Fingers are jointless (FetchReach blocks them and resets them to 0 every step).
    fusestatic merges all of these into their parents.
  - Collisions: only two fingertip spheres (flush with the bottom of FetchReach's finger boxes,
    with friction) against a plane at the table top. FetchReach has 8 box-box contact points
    there (condim 4), which MJX runs ~6x slower; the solref time constant is halved (0.015 ->
    0.0075) so the 2 points give the same resting penetration (pushed down: grip z 0.4166 vs
    0.4169). Two more contact pairs (the tips vs one more geom) cost ~30% of the MJX speed on
    CPU, so none of these is modelled: the table's edges (the plane is infinite: past the far
    and side edges FetchReach lets the gripper drop, here it stays at the table top; past the
    near edge FetchReach's base top at z 0.359 stops it ~3.5 cm lower than here), the base, the
    floor, the palm, and the head meshes stopping a raised upper arm (shoulder lift < ~ -1.15,
    grip far above the start). Also not modelled: the finger joints giving way sideways while
    the fingers are dragged over the table.
  - Newton with 4 iterations / 8 line-search steps (FetchReach: 100 / 50; same trajectories).
-->
<mujoco model="fetch_reach_mjx">
  <compiler angle="radian" inertiafromgeom="false" fusestatic="true" autolimits="true"/>
  <option timestep="0.002" solver="Newton" iterations="4" ls_iterations="8"/>

  <default>
    <default class="fetch">
      <joint armature="1" damping="50" frictionloss="0" stiffness="0"/>
      <geom contype="0" conaffinity="0" type="capsule" size="0.04" rgba="1 1 1 1"/>
      <default class="blue">
        <geom rgba="0.086 0.506 0.767 1"/>
      </default>
      <default class="grey">
        <geom rgba="0.356 0.361 0.376 1"/>
      </default>
      <!-- The only collision geoms on the robot (contype 1 vs the table plane's conaffinity
           1). FetchReach's finger/table contact mixes to solimp 0.945 0.97 0.0055, solref
           0.015 1 with 8 points; the time constant is halved for 2 points (see the header). -->
      <default class="fingertip">
        <geom type="sphere" size="0.007" contype="1" conaffinity="0" condim="3" margin="0.001"
              solimp="0.945 0.97 0.0055" solref="0.0075 1" friction="1 0.005 0.0001"
              rgba="0.356 0.361 0.376 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light directional="true" ambient="0.2 0.2 0.2" diffuse="0.8 0.8 0.8" pos="0 0 4" dir="0 0 -1"/>
    <geom name="floor0" type="plane" size="1.5 1.5 0.05" pos="0.8 0.75 0" rgba="0.2 0.2 0.2 1"
          contype="0" conaffinity="0"/>
    <!-- FetchReach's table0 (top at z = 0.4, x 1.05..1.55, y 0.4..1.1), visual only. -->
    <geom name="table0" type="box" size="0.25 0.35 0.2" pos="1.3 0.75 0.2"
          rgba="0.93 0.93 0.93 1" contype="0" conaffinity="0"/>
    <!-- What the fingertips touch: the table top, as an (infinite) plane. -->
    <geom name="table_top" type="plane" size="0.25 0.35 0.01" pos="1.3 0.75 0.4"
          rgba="0.93 0.93 0.93 0" contype="0" conaffinity="1" condim="3"
          solimp="0.945 0.97 0.0055" solref="0.0075 1"/>

    <body mocap="true" name="robot0:mocap" pos="0 0 0">
      <geom type="box" size="0.005 0.005 0.005" rgba="0 0.5 0 0.7" contype="0" conaffinity="0"/>
    </body>

    <!-- base_link, fixed at (0.2869 + 0.4049, 0.2641 + 0.48, 0): its collision mesh's bounding
         box, visual only. -->
    <geom name="robot0:base_link" type="box" size="0.287 0.264 0.1795" pos="0.6918 0.7441 0.1795"
          rgba="0.356 0.361 0.376 1" contype="0" conaffinity="0"/>

    <body childclass="fetch" name="robot0:torso_lift_link" pos="0.6049 0.7441 0.3774">
      <inertial diaginertia="0.3365 0.3354 0.0943" mass="10.7796" pos="-0.0013 -0.0009 0.2935"
                quat="0.9993 -0.0006 0.0336 0.0185"/>
      <joint name="robot0:torso_lift_joint" type="slide" axis="0 0 1" range="0.0386 0.3861"
             damping="1e+07"/>
      <geom type="box" size="0.12 0.18 0.35" pos="-0.05 0 0.35" rgba="1 1 1 1"/>
      <body name="robot0:head_pan_link" pos="0.0531 0 0.603">
        <inertial diaginertia="0.0185 0.0128 0.0095" mass="2.2556" pos="0.0321 0.0161 0.039"
                  quat="0.5148 0.5451 -0.453 0.4823"/>
        <geom class="grey" type="box" size="0.16 0.14 0.058" pos="0.036 0 0.055"/>
        <body name="robot0:head_tilt_link" pos="0.1425 0 0.058">
          <inertial diaginertia="0.0063 0.0059 0.0014" mass="0.9087" pos="0.0081 0.0025 0.0113"
                    quat="0.6458 0.66 -0.274 0.2689"/>
          <geom class="blue" type="box" size="0.055 0.105 0.055"/>
        </body>
      </body>

      <body name="robot0:shoulder_pan_link" pos="0.1195 0 0.3486">
        <inertial diaginertia="0.009 0.0086 0.0041" mass="2.5587" pos="0.0927 -0.0056 0.0564"
                  quat="-0.1364 0.7624 -0.1562 0.613"/>
        <joint name="robot0:shoulder_pan_joint" axis="0 0 1" range="-1.6056 1.6056"/>
        <geom fromto="0 0 0.02 0.117 0 0.06" size="0.055"/>
        <body name="robot0:shoulder_lift_link" pos="0.117 0 0.06">
          <inertial diaginertia="0.0116 0.0112 0.0023" mass="2.6615" pos="0.1432 0.0072 -0.0001"
                    quat="0.4382 0.4382 0.555 0.555"/>
          <joint name="robot0:shoulder_lift_joint" axis="0 1 0" range="-1.221 1.518"/>
          <geom class="blue" fromto="0 0 0 0.219 0 0" size="0.05"/>
          <body name="robot0:upperarm_roll_link" pos="0.219 0 0">
            <inertial diaginertia="0.0047 0.0045 0.0019" mass="2.3311" pos="0.1165 0.0014 0"
                      quat="-0.0136 0.707 0.0136 0.707"/>
            <joint name="robot0:upperarm_roll_joint" axis="1 0 0" limited="false"/>
            <geom fromto="0 0 0 0.133 0 0" size="0.052"/>
            <body name="robot0:elbow_flex_link" pos="0.133 0 0">
              <inertial diaginertia="0.0086 0.0084 0.002" mass="2.1299" pos="0.1279 0.0073 0"
                        quat="0.4332 0.4332 0.5589 0.5589"/>
              <joint name="robot0:elbow_flex_joint" axis="0 1 0" range="-2.251 2.251"/>
              <geom class="blue" fromto="0 0 0 0.197 0 0" size="0.045"/>
              <body name="robot0:forearm_roll_link" pos="0.197 0 0">
                <inertial diaginertia="0.0035 0.0031 0.0015" mass="1.6563" pos="0.1097 -0.0266 0"
                          quat="-0.0715 0.7035 0.0715 0.7035"/>
                <joint name="robot0:forearm_roll_joint" axis="1 0 0" limited="false"
                       armature="2.7538" damping="3.5247" stiffness="10"/>
                <geom fromto="0 0 0 0.1245 0 0" size="0.04"/>
                <body name="robot0:wrist_flex_link" pos="0.1245 0 0">
                  <inertial diaginertia="0.0042 0.0042 0.0018" mass="1.725"
                            pos="0.0882 0.0009 -0.0001" quat="0.4895 0.4895 0.5103 0.5103"/>
                  <joint name="robot0:wrist_flex_joint" axis="0 1 0" range="-2.16 2.16"/>
                  <geom class="blue" fromto="0 0 0 0.1385 0 0" size="0.04"/>
                  <body name="robot0:wrist_roll_link" pos="0.1385 0 0">
                    <inertial diaginertia="0.0001 0.0001 0.0001" mass="0.1354"
                              pos="0.0095 0.0004 -0.0002"/>
                    <joint name="robot0:wrist_roll_joint" axis="1 0 0" limited="false"/>
                    <geom fromto="0 0 0 0.03 0 0" size="0.04"/>
                    <body name="robot0:gripper_link" pos="0.1664 0 0">
                      <inertial diaginertia="0.0024 0.0019 0.0013" mass="1.5175"
                                pos="-0.09 -0.0001 -0.0017" quat="0 0.7071 0 0.7071"/>
                      <!-- Palm: the gripper mesh's bounding box, visual only. -->
                      <geom class="grey" type="box" size="0.061 0.063 0.04" pos="-0.093 0 0"/>
                      <!-- Fingers: FetchReach's boxes 0.0385 x 0.007 x 0.0135 (visual here); the
                           tip spheres sit at the box centre lines with their bottom flush with
                           the box bottom (local +x points down at the reset orientation). -->
                      <body name="robot0:r_gripper_finger_link" pos="0 0.0159 0">
                        <inertial diaginertia="0.1 0.1 0.1" mass="4" pos="-0.01 0 0"/>
                        <geom class="grey" type="box" size="0.0385 0.007 0.0135" pos="0 -0.008 0"/>
                        <geom name="robot0:r_fingertip" class="fingertip" pos="0.0315 -0.008 0"/>
                      </body>
                      <body name="robot0:l_gripper_finger_link" pos="0 -0.0159 0">
                        <inertial diaginertia="0.1 0.1 0.1" mass="4" pos="-0.01 0 0"/>
                        <geom class="grey" type="box" size="0.0385 0.007 0.0135" pos="0 0.008 0"/>
                        <geom name="robot0:l_fingertip" class="fingertip" pos="0.0315 0.008 0"/>
                      </body>
                      <site name="robot0:grip" pos="0.02 0 0" size="0.02" rgba="0 0 0 0"/>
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

  <equality>
    <!-- Identity relpose, as FetchReach's reset_mocap_welds sets it. -->
    <weld body1="robot0:mocap" body2="robot0:gripper_link" relpose="0 0 0 1 0 0 0"
          solimp="0.9 0.95 0.001" solref="0.02 1"/>
  </equality>
</mujoco>
