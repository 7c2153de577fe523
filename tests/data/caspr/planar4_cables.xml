<?xml version="1.0" encoding="utf-8"?>
<!-- Written for cdpr's tests in CASPR's model format; the robot is cdpr's own. -->
<!DOCTYPE cables SYSTEM "../../templates/cables.dtd">
<cables default_cable_set="WORKING">
  <cable_set id="WORKING">
    <cable_ideal name="1" attachment_reference="joint">
      <properties>
        <force_min>2</force_min>
        <force_max>60</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>0.6 0.6 0</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.15 0.05 0</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="2" attachment_reference="joint">
      <properties>
        <force_min>2</force_min>
        <force_max>60</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-0.6 0.6 0</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.15 0.05 0</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="3" attachment_reference="joint">
      <properties>
        <force_min>2</force_min>
        <force_max>60</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-0.6 -0.6 0</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.15 -0.05 0</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="4" attachment_reference="joint">
      <properties>
        <force_min>2</force_min>
        <force_max>60</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>0.6 -0.6 0</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.15 -0.05 0</location>
        </attachment>
      </attachments>
    </cable_ideal>
  </cable_set>
</cables>
