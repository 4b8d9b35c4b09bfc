<!-- rssim scene format: one complete, annotated example.
     An rssim scene is a Mitsuba 3 XML scene plus two things:
       1. the `rolling_shutter` sensor (its parameters are listed below), and
       2. keyframed motion, written as Mitsuba's upcoming animated transforms:
            <animation name="to_world">
              <transform time="t0"> ...translate/rotate/scale/matrix/lookat... </transform>
              <transform time="t1"> ... </transform>
            </animation>
          on the sensor, on shapes and on instances.  Times are seconds on the clock of
          frame k's centre, t_k = k / frame_rate; spacing is free; translation and scale
          are interpolated linearly, rotation by slerp (shortest arc: keep steps under
          180 degrees); outside the keyframes a pose is held (with a warning).
     rssim strips the animations before Mitsuba sees the XML.  Relative file names
     resolve against this file's folder.  <default> parameters work as in Mitsuba and are
     overridden with `-D name=value`.
     Render:  rssim render scenes/example_annotated.xml (out folder, frames, spp).  -->
<scene version="3.0.0">
  <default name="width" value="320"/>
  <default name="height" value="240"/>

  <integrator type="path"><integer name="max_depth" value="4"/></integrator>

  <sensor type="rolling_shutter">
    <!-- pinhole optics, as Mitsuba's perspective sensor -->
    <float name="fov" value="60"/>                   <!-- degrees along fov_axis -->
    <string name="fov_axis" value="x"/>              <!-- x, y, diagonal, smaller, larger -->
    <float name="near_clip" value="0.01"/>
    <float name="far_clip" value="1000"/>
    <!-- timing (seconds): frame k is centred at k / frame_rate -->
    <float name="frame_rate" value="15"/>
    <float name="exposure_time" value="0.016"/>     <!-- t_e: rs_blur, gs_blur -->
    <float name="gs_exposure_time" value="0.002"/>  <!-- t_gs: gs_sharp, rs_sharp, gs_sharp_first/last -->
    <float name="readout_time" value="0.016"/>      <!-- all M lines; or line_time = readout_time / M -->
    <string name="readout_direction" value="top_to_bottom"/>  <!-- or bottom_to_top, left_to_right, right_to_left -->
    <!-- a handheld pan: the camera pose is evaluated per ray, at the ray's own time -->
    <animation name="to_world">
      <transform time="-0.05"><lookat origin="-0.4, 1.0, -5" target="0, 0.6, 0" up="0, 1, 0"/></transform>
      <transform time="0.1"><rotate y="1" angle="1.5"/><lookat origin="-0.1, 1.05, -5" target="0, 0.6, 0" up="0, 1, 0"/></transform>
      <transform time="0.4"><rotate y="1" angle="-2"/><lookat origin="0.6, 0.95, -5" target="0, 0.6, 0" up="0, 1, 0"/></transform>
    </animation>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>  <!-- default spp -->
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="box"/>                           <!-- always a box: a wider filter would mix line times -->
    </film>
  </sensor>

  <emitter type="constant"><rgb name="radiance" value="0.5, 0.55, 0.6"/></emitter>
  <emitter type="directional"><vector name="direction" x="0.3" y="-1" z="0.5"/><rgb name="irradiance" value="2"/></emitter>

  <!-- static scenery: plain Mitsuba -->
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="10"/></transform>
    <bsdf type="diffuse">
      <texture type="checkerboard" name="reflectance">
        <rgb name="color0" value="0.15"/><rgb name="color1" value="0.7"/>
        <transform name="to_uv"><scale value="10"/></transform>
      </texture>
    </bsdf>
  </shape>

  <!-- a moving, spinning, growing ball (shape with a to_world parameter) -->
  <shape type="sphere" id="ball">
    <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.8, 0.2, 0.1"/></bsdf>
    <animation name="to_world">
      <transform time="-0.05"><scale value="0.4"/><translate x="-1.5" y="0.4" z="0"/></transform>
      <transform time="0.2"><scale value="0.5"/><rotate y="1" angle="90"/><translate x="0" y="0.5" z="0"/></transform>
      <transform time="0.4"><scale value="0.4"/><rotate y="1" angle="170"/><translate x="1.5" y="0.4" z="0"/></transform>
    </animation>
  </shape>

  <!-- a moving triangle mesh (its vertices are moved): any <shape type="obj|ply|cube|..."> -->
  <shape type="cube" id="crate">
    <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.8"/></bsdf>
    <animation name="to_world">
      <transform time="-0.05"><scale value="0.3"/><translate x="1.0" y="0.3" z="1.5"/></transform>
      <transform time="0.4"><scale value="0.3"/><rotate y="1" angle="60"/><translate x="-0.5" y="0.3" z="1.5"/></transform>
    </animation>
  </shape>

  <!-- an animated instance of a shape group (shapes inside a group cannot be animated) -->
  <shape type="shapegroup" id="post">
    <shape type="cylinder"><float name="radius" value="0.05"/>
      <point name="p0" x="0" y="0" z="0"/><point name="p1" x="0" y="1.2" z="0"/></shape>
    <shape type="sphere"><point name="center" x="0" y="1.2" z="0"/><float name="radius" value="0.12"/></shape>
  </shape>
  <shape type="instance" id="walker">
    <ref id="post"/>
    <animation name="to_world">
      <transform time="-0.05"><translate x="2.0" z="-1"/></transform>
      <transform time="0.4"><translate x="1.2" z="-1.4"/></transform>
    </animation>
  </shape>
</scene>
