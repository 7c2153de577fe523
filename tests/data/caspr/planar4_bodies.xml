<?xml version="1.0" encoding="utf-8"?>
<!-- Written for cdpr's tests in CASPR's model format; the robot is cdpr's own. -->
<!DOCTYPE bodies_system SYSTEM "../../templates/bodies.dtd">
<bodies_system>
  <links display_range="-8 8 -6 6 0 6" view_angle="-30 30">
    <link_rigid num="1" name="plate">
      <joint type="PLANAR_XY" q_initial="0 0 0"/>
      <physical>
        <mass>1</mass>
        <com_location>0 0 0</com_location>
        <end_location>0 0 0</end_location>
        <inertia ref="com">
          <Ixx>1</Ixx><Iyy>1</Iyy><Izz>1</Izz><Ixy>0</Ixy><Ixz>0</Ixz><Iyz>0</Iyz>
        </inertia>
      </physical>
      <parent>
        <num>0</num>
        <location>0 0 0</location>
      </parent>
    </link_rigid>
  </links>
</bodies_system>
