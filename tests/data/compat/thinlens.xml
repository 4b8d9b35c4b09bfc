<!-- A thin-lens camera (Mitsuba's thinlens): depth of field on every rssim stream. -->
<scene version="3.0.0">
  <default name="aperture" value="0.05"/>
  <sensor type="thinlens">
    <float name="fov" value="40"/>
    <float name="aperture_radius" value="$aperture"/>
    <float name="focus_distance" value="3"/>
    <transform name="to_world"><lookat origin="0, 1, -4" target="0, 0.5, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
    <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="16"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="sphere" id="ball"><float name="radius" value="0.5"/><bsdf type="diffuse"/></shape>
</scene>
