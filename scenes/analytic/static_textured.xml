<!-- Analytic test scene: a checkerboard floor, a diffuse and a glossy sphere under a
     constant sky and a sun; full light transport (path, max_depth 4).  Nothing moves
     unless cam_x0 != cam_x1, so every shutter must give the same expected image. -->
<scene version="3.0.0">
  <default name="width" value="64"/>
  <default name="height" value="48"/>
  <default name="line_time" value="0.0003"/>
  <default name="exposure" value="0.016"/>
  <default name="gs_exposure" value="0.002"/>
  <default name="cam_x0" value="0"/>
  <default name="cam_x1" value="0"/>
  <default name="spp" value="32"/>

  <integrator type="path"><integer name="max_depth" value="4"/></integrator>

  <sensor type="rolling_shutter">
    <float name="fov" value="50"/>
    <float name="exposure_time" value="$exposure"/>
    <float name="gs_exposure_time" value="$gs_exposure"/>
    <float name="line_time" value="$line_time"/>
    <animation name="to_world">
      <transform time="0">
        <lookat origin="0, 1.2, -4" target="0, 0.4, 0" up="0, 1, 0"/>
        <translate x="$cam_x0"/>
      </transform>
      <transform time="1">
        <lookat origin="0, 1.2, -4" target="0, 0.4, 0" up="0, 1, 0"/>
        <translate x="$cam_x1"/>
      </transform>
    </animation>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="6"/></transform>
    <bsdf type="diffuse">
      <texture type="checkerboard" name="reflectance">
        <rgb name="color0" value="0.1, 0.1, 0.1"/>
        <rgb name="color1" value="0.8, 0.7, 0.5"/>
        <transform name="to_uv"><scale value="8"/></transform>
      </texture>
    </bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="-0.7" y="0.5" z="0"/><float name="radius" value="0.5"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.4, 0.8"/></bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="0.7" y="0.5" z="0.3"/><float name="radius" value="0.5"/>
    <bsdf type="roughconductor"><float name="alpha" value="0.15"/></bsdf>
  </shape>
  <emitter type="constant"><rgb name="radiance" value="0.4, 0.5, 0.6"/></emitter>
  <emitter type="directional">
    <vector name="direction" x="0.4" y="-1" z="0.6"/>
    <rgb name="irradiance" value="2.5, 2.3, 2.0"/>
  </emitter>
</scene>
