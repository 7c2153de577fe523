<?xml version="1.0" encoding="utf-8"?>
<!-- Written for cdpr's tests in CASPR's model format; the robot is cdpr's own. -->
<!DOCTYPE cables SYSTEM "../../templates/cables.dtd">
<cables default_cable_set="WORKING">
  <cable_set id="WORKING">
    <cable_ideal name="winch 1" attachment_reference="joint">
      <properties>
        <force_min>1</force_min>
        <force_max>40</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>0.6 0 1</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.05 0 0.02</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="winch 2" attachment_reference="joint">
      <properties>
        <force_min>1</force_min>
        <force_max>40</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>0.1854 0.4755 1</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.0155 0.0476 0.02</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="winch 3" attachment_reference="joint">
      <properties>
        <force_min>1</force_min>
        <force_max>40</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-0.4854 0.2939 1</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.0405 0.0294 0.02</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="winch 4" attachment_reference="joint">
      <properties>
        <force_min>1</force_min>
        <force_max>40</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-0.4854 -0.2939 1</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.0405 -0.0294 0.02</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="winch 5" attachment_reference="joint">
      <properties>
        <force_min>1</force_min>
        <force_max>40</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>0.1854 -0.4755 1</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.0155 -0.0476 0.02</location>
        </attachment>
      </attachments>
    </cable_ideal>
  </cable_set>
</cables>
