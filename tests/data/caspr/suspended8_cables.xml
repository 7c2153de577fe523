<?xml version="1.0" encoding="utf-8"?>
<!-- Written for cdpr's tests in CASPR's model format; the robot is cdpr's own. -->
<!DOCTYPE cables SYSTEM "../../templates/cables.dtd">
<cables default_cable_set="WORKING">
  <cable_set id="WORKING">
    <cable_ideal name="1" attachment_reference="joint">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-6.7 -5 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.5 -0.4 0</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="2" attachment_reference="joint">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-7 -4.7 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.5 -0.4 0.8</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="3" attachment_reference="joint">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-6.7 5 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.5 0.4 0</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="4" attachment_reference="joint">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>-7 4.7 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.5 0.4 0.8</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="5" attachment_reference="com">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>6.7 5 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.5 0.4 -0.3</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="6" attachment_reference="com">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>7 4.7 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.5 0.4 0.5</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="7" attachment_reference="com">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>6.7 -5 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>0.5 -0.4 -0.3</location>
        </attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="8" attachment_reference="com">
      <properties>
        <force_min>50</force_min>
        <force_max>4000</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>7 -4.7 5.5</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>-0.5 -0.4 0.5</location>
        </attachment>
      </attachments>
    </cable_ideal>
  </cable_set>
  <cable_set id="BROKEN">
    <cable_vsd name="spring 1">
      <properties><force_min>0</force_min><force_max>10</force_max></properties>
    </cable_vsd>
  </cable_set>
</cables>
