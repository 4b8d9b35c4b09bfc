<!-- Analytic test scene: the shadow of a moving occluder on a still, lit plane.
     A fronto-parallel white plane at depth Z is lit by a directional light travelling
     along (-slope, 0, 1); a black half-plane occluder at depth Z - gap, covering world
     x >= e(t), moves with e(t) lerped from plane_x0 at t0 to plane_x1 at t1.  The camera
     is still at the origin looking along +z.  The shadow's edge lies on the plane at
     x = e(t) - slope * gap, so its image column is  u = W/2 - f (e(t) - slope * gap) / Z
     (world +x is the image's left): per RS line at that line's time, carried by shadow
     rays only (max_depth 2, no other light).  The occluder's own edge lies inside the
     shadow and shows no step. -->
<scene version="3.0.0">
  <default name="width" value="128"/>
  <default name="height" value="96"/>
  <default name="fov" value="65.2"/>
  <default name="line_time" value="0.0004"/>
  <default name="direction" value="top_to_bottom"/>
  <default name="depth" value="2"/>
  <default name="occluder_depth" value="1.5"/>
  <default name="light_slope" value="1"/>
  <default name="t0" value="0"/>
  <default name="t1" value="0.2"/>
  <default name="plane_x0" value="-1"/>
  <default name="plane_x1" value="1"/>
  <default name="spp" value="16"/>

  <integrator type="path"><integer name="max_depth" value="2"/></integrator>

  <sensor type="rolling_shutter">
    <float name="fov" value="$fov"/>
    <float name="line_time" value="$line_time"/>
    <string name="readout_direction" value="$direction"/>
    <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <emitter type="directional">
    <vector name="direction" x="-$light_slope" y="0" z="1"/>
    <rgb name="irradiance" value="3.14159"/>
  </emitter>

  <shape type="rectangle" id="receiver">
    <transform name="to_world">
      <rotate y="1" angle="180"/><scale value="10"/><translate z="$depth"/>
    </transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="1"/></bsdf>
  </shape>

  <shape type="rectangle" id="occluder">
    <animation name="to_world">
      <transform time="$t0">
        <rotate y="1" angle="180"/><scale value="10"/><translate x="10"/>
        <translate x="$plane_x0" z="$occluder_depth"/>
      </transform>
      <transform time="$t1">
        <rotate y="1" angle="180"/><scale value="10"/><translate x="10"/>
        <translate x="$plane_x1" z="$occluder_depth"/>
      </transform>
    </animation>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
  </shape>
</scene>
