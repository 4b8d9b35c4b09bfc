<!-- Analytic test scene: one thin emissive blade (radius 0 to 1 m) spinning about the
     optical axis from $angle0 to $angle1 degrees over 0.2 s, $depth m in front of a static
     camera, on black.  In the image the blade points along phi(t) = alpha(t) - 180 deg,
     alpha(t) = angle0 + w t with w = (angle1 - angle0) / 0.2 s, so along a rolling
     shutter phi advances by w * line_time per line: the propeller curve in closed form.
     The keyframes are under 180 degrees apart, so slerp keeps the sense of rotation. -->
<scene version="3.0.0">
  <default name="width" value="128"/>
  <default name="height" value="96"/>
  <default name="line_time" value="0.0004"/>
  <default name="exposure" value="0.016"/>
  <default name="gs_exposure" value="0.001"/>
  <default name="depth" value="2"/>
  <default name="angle0" value="60"/>
  <default name="angle1" value="132"/>
  <default name="spp" value="32"/>

  <integrator type="path"><integer name="max_depth" value="1"/></integrator>
  <sensor type="rolling_shutter">
    <float name="fov" value="65.2"/>
    <float name="exposure_time" value="$exposure"/>
    <float name="gs_exposure_time" value="$gs_exposure"/>
    <float name="line_time" value="$line_time"/>
    <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/><integer name="height" value="$height"/>
      <rfilter type="box"/>
    </film>
  </sensor>
  <!-- blade.obj starts at its own origin, so the object rotates about the hub: keyframes
       interpolate translation linearly, and an offset inside the animated transform
       would travel along a chord, not an arc. -->
  <shape type="obj" id="blade">
    <string name="filename" value="blade.obj"/>
    <animation name="to_world">
      <transform time="0"><rotate z="1" angle="$angle0"/><translate z="$depth"/></transform>
      <transform time="0.2"><rotate z="1" angle="$angle1"/><translate z="$depth"/></transform>
    </animation>
    <emitter type="area"><rgb name="radiance" value="1"/></emitter>
  </shape>
</scene>
