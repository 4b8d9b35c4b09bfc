<!-- rssim demo: a street seen from a car driving at 8 m/s with sway and shake, an
     oncoming car (12 m/s) and a car crossing at an intersection (14 m/s).
     640x480, 15 fps, RS exposure 16 ms, readout 16 ms top to bottom, GS 2 ms.
     `make demo` renders frames 0-3 at 16 spp (rs_blur, gs_sharp).
     Assets: scenes/demo_street/make_assets.py (procedural textures, trimesh meshes). -->
<scene version="3.0.0">
  <default name="width" value="640"/>
  <default name="height" value="480"/>
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>

  <sensor type="rolling_shutter">
    <float name="fov" value="70"/>
    <float name="frame_rate" value="15"/>
    <float name="exposure_time" value="0.016"/>
    <float name="gs_exposure_time" value="0.002"/>
    <float name="readout_time" value="0.016"/>
    <string name="readout_direction" value="top_to_bottom"/>
    <animation name="to_world">
      <transform time="-0.10">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="-0.761"/><rotate x="1" angle="-0.533"/><rotate y="1" angle="-1.768"/>
        <translate x="1.6" y="1.4" z="-5.800"/>
      </transform>
      <transform time="0.00">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="0.000"/><rotate x="1" angle="0.505"/><rotate y="1" angle="0.000"/>
        <translate x="1.6" y="1.4" z="-5.000"/>
      </transform>
      <transform time="0.10">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="0.761"/><rotate x="1" angle="0.028"/><rotate y="1" angle="1.768"/>
        <translate x="1.6" y="1.4" z="-4.200"/>
      </transform>
      <transform time="0.20">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="0.470"/><rotate x="1" angle="-0.533"/><rotate y="1" angle="2.500"/>
        <translate x="1.6" y="1.4" z="-3.400"/>
      </transform>
      <transform time="0.30">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="-0.470"/><rotate x="1" angle="0.505"/><rotate y="1" angle="1.768"/>
        <translate x="1.6" y="1.4" z="-2.600"/>
      </transform>
      <transform time="0.40">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="-0.761"/><rotate x="1" angle="0.028"/><rotate y="1" angle="0.000"/>
        <translate x="1.6" y="1.4" z="-1.800"/>
      </transform>
      <transform time="0.50">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="0.000"/><rotate x="1" angle="-0.533"/><rotate y="1" angle="-1.768"/>
        <translate x="1.6" y="1.4" z="-1.000"/>
      </transform>
      <transform time="0.60">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="0.761"/><rotate x="1" angle="0.505"/><rotate y="1" angle="-2.500"/>
        <translate x="1.6" y="1.4" z="-0.200"/>
      </transform>
      <transform time="0.70">
        <lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>
        <rotate z="1" angle="0.470"/><rotate x="1" angle="0.028"/><rotate y="1" angle="-1.768"/>
        <translate x="1.6" y="1.4" z="0.600"/>
      </transform>
    </animation>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <emitter type="sunsky">
    <vector name="sun_direction" x="-0.45" y="0.75" z="0.5"/>
    <float name="turbidity" value="3"/>
    <float name="sun_scale" value="4"/>
    <float name="sky_scale" value="5"/>
  </emitter>

  <bsdf type="roughconductor" id="metal"><string name="material" value="Al"/><float name="alpha" value="0.3"/></bsdf>
  <bsdf type="diffuse" id="bark"><rgb name="reflectance" value="0.18, 0.12, 0.08"/></bsdf>
  <bsdf type="diffuse" id="leaves"><rgb name="reflectance" value="0.10, 0.25, 0.07"/></bsdf>
  <bsdf type="diffuse" id="tyre"><rgb name="reflectance" value="0.03, 0.03, 0.03"/></bsdf>

  <!-- road (z forward, y up), sidewalks with curbs, a cross street at z = 14 -->
  <shape type="rectangle">
    <transform name="to_world"><scale value="200"/><rotate x="1" angle="-90"/><translate y="-0.02" z="50"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.2, 0.2"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="100" y="0.075"/><rotate y="1" angle="90"/><translate x="4" y="0.075" z="50"/></transform>
    <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.48"/></bsdf></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="100" y="0.075"/><rotate y="1" angle="90"/><translate x="-4" y="0.075" z="50"/></transform>
    <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.48"/></bsdf></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="4" y="100"/><rotate x="1" angle="-90"/><translate z="50"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="asphalt.png"/>
      <transform name="to_uv"><scale x="1" y="8"/></transform></texture></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="60" y="4"/><rotate x="1" angle="-90"/><translate y="-0.01" z="14"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.16, 0.16, 0.17"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="3" y="100"/><rotate x="1" angle="-90"/><translate x="7" y="0.15" z="50"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="pavement.png"/>
      <transform name="to_uv"><scale x="2" y="66"/></transform></texture></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="3" y="100"/><rotate x="1" angle="-90"/><translate x="-7" y="0.15" z="50"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="pavement.png"/>
      <transform name="to_uv"><scale x="2" y="66"/></transform></texture></bsdf>
  </shape>

  <!-- buildings -->
  <shape type="cube">
    <transform name="to_world"><scale x="5.55" y="10.28" z="5.88"/><translate x="-12.55" y="10.28" z="-19.12"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.64" y="4.04" z="6.62"/><translate x="-12.64" y="4.04" z="-5.97"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_a.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.56" y="6.12" z="5.40"/><translate x="-11.56" y="6.12" z="7.31"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.99" y="7.87" z="5.51"/><translate x="-12.99" y="7.87" z="19.06"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_a.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.43" y="10.92" z="5.87"/><translate x="-11.43" y="10.92" z="31.70"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.03" y="4.25" z="4.13"/><translate x="-12.03" y="4.25" z="42.73"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_a.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.03" y="8.40" z="6.75"/><translate x="-12.03" y="8.40" z="54.47"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_a.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.38" y="5.35" z="4.04"/><translate x="-12.38" y="5.35" z="65.86"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.66" y="4.03" z="5.11"/><translate x="-12.66" y="4.03" z="75.54"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.69" y="7.57" z="6.64"/><translate x="-12.69" y="7.57" z="87.91"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_a.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.08" y="4.64" z="6.23"/><translate x="-12.08" y="4.64" z="101.84"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.12" y="8.19" z="5.08"/><translate x="-11.12" y="8.19" z="114.50"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.63" y="5.05" z="4.97"/><translate x="12.63" y="5.05" z="-20.03"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.28" y="8.24" z="5.77"/><translate x="12.28" y="8.24" z="-7.82"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.48" y="7.08" z="4.45"/><translate x="11.48" y="7.08" z="3.52"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_a.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.34" y="5.51" z="6.90"/><translate x="12.34" y="5.51" z="15.29"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.26" y="8.64" z="6.62"/><translate x="11.26" y="8.64" z="29.47"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.29" y="7.99" z="6.71"/><translate x="11.29" y="7.99" z="44.24"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.36" y="7.87" z="6.78"/><translate x="11.36" y="7.87" z="58.27"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.82" y="6.63" z="5.71"/><translate x="11.82" y="6.63" z="71.83"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.94" y="10.13" z="4.11"/><translate x="11.94" y="10.13" z="82.24"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="4.74" y="4.18" z="6.25"/><translate x="11.74" y="4.18" z="93.30"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.32" y="10.77" z="4.37"/><translate x="12.32" y="10.77" z="104.26"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_c.png"/></texture></bsdf>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale x="5.18" y="6.41" z="6.62"/><translate x="12.18" y="6.41" z="116.17"/></transform>
    <bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="facade_b.png"/></texture></bsdf>
  </shape>

  <!-- street furniture and foliage -->
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="0"/><point name="p1" x="-4.6" y="5" z="0"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="14"/><point name="p1" x="-4.6" y="5" z="14"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="28"/><point name="p1" x="-4.6" y="5" z="28"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="42"/><point name="p1" x="-4.6" y="5" z="42"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="56"/><point name="p1" x="-4.6" y="5" z="56"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="70"/><point name="p1" x="-4.6" y="5" z="70"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="84"/><point name="p1" x="-4.6" y="5" z="84"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-4.6" y="0" z="98"/><point name="p1" x="-4.6" y="5" z="98"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="7"/><point name="p1" x="4.6" y="5" z="7"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="21"/><point name="p1" x="4.6" y="5" z="21"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="35"/><point name="p1" x="4.6" y="5" z="35"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="49"/><point name="p1" x="4.6" y="5" z="49"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="63"/><point name="p1" x="4.6" y="5" z="63"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="77"/><point name="p1" x="4.6" y="5" z="77"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="91"/><point name="p1" x="4.6" y="5" z="91"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="4.6" y="0" z="105"/><point name="p1" x="4.6" y="5" z="105"/><float name="radius" value="0.08"/><ref id="metal"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="4"/><point name="p1" x="-5.8" y="2.4" z="4"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="4"/><float name="radius" value="1.14"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="18"/><point name="p1" x="-5.8" y="2.4" z="18"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="18"/><float name="radius" value="1.21"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="32"/><point name="p1" x="-5.8" y="2.4" z="32"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="32"/><float name="radius" value="1.31"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="46"/><point name="p1" x="-5.8" y="2.4" z="46"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="46"/><float name="radius" value="1.36"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="60"/><point name="p1" x="-5.8" y="2.4" z="60"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="60"/><float name="radius" value="1.06"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="74"/><point name="p1" x="-5.8" y="2.4" z="74"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="74"/><float name="radius" value="1.37"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="-5.8" y="0" z="88"/><point name="p1" x="-5.8" y="2.4" z="88"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="-5.8" y="3.2" z="88"/><float name="radius" value="1.00"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="11"/><point name="p1" x="5.8" y="2.4" z="11"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="11"/><float name="radius" value="1.30"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="25"/><point name="p1" x="5.8" y="2.4" z="25"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="25"/><float name="radius" value="1.32"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="39"/><point name="p1" x="5.8" y="2.4" z="39"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="39"/><float name="radius" value="1.05"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="53"/><point name="p1" x="5.8" y="2.4" z="53"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="53"/><float name="radius" value="1.17"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="67"/><point name="p1" x="5.8" y="2.4" z="67"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="67"/><float name="radius" value="1.33"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="81"/><point name="p1" x="5.8" y="2.4" z="81"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="81"/><float name="radius" value="1.01"/><ref id="leaves"/></shape>
  <shape type="cylinder"><point name="p0" x="5.8" y="0" z="95"/><point name="p1" x="5.8" y="2.4" z="95"/><float name="radius" value="0.12"/><ref id="bark"/></shape>
  <shape type="sphere"><point name="center" x="5.8" y="3.2" z="95"/><float name="radius" value="1.25"/><ref id="leaves"/></shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="0.6" y="0.6"/><rotate y="1" angle="180"/><translate x="4.6" y="3.6" z="20.9"/></transform>
    <bsdf type="twosided"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance"><rgb name="color0" value="0.8, 0.05, 0.05"/><rgb name="color1" value="0.9, 0.9, 0.9"/><transform name="to_uv"><scale value="4"/></transform></texture></bsdf></bsdf>
  </shape>

  <!-- independently moving objects (body and wheels share one motion each) -->
  <shape type="obj" id="oncoming_body">
    <string name="filename" value="car_body.obj"/>
    <animation name="to_world">
      <transform time="-0.1"><rotate y="1" angle="0"/><translate x="-1.9" y="0" z="16.0"/></transform>
      <transform time="0.7"><rotate y="1" angle="0"/><translate x="-1.9" y="0" z="6.4"/></transform>
    </animation>
    <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.6, 0.04, 0.03"/><float name="alpha" value="0.1"/></bsdf>
  </shape>
  <shape type="obj" id="oncoming_wheels">
    <string name="filename" value="car_wheels.obj"/>
    <animation name="to_world">
      <transform time="-0.1"><rotate y="1" angle="0"/><translate x="-1.9" y="0" z="16.0"/></transform>
      <transform time="0.7"><rotate y="1" angle="0"/><translate x="-1.9" y="0" z="6.4"/></transform>
    </animation>
    <ref id="tyre"/>
  </shape>
  <shape type="obj" id="crossing_body">
    <string name="filename" value="car_body.obj"/>
    <animation name="to_world">
      <transform time="-0.1"><rotate y="1" angle="90"/><translate x="-9.0" y="0" z="15.5"/></transform>
      <transform time="0.7"><rotate y="1" angle="90"/><translate x="2.2" y="0" z="15.5"/></transform>
    </animation>
    <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.05, 0.15, 0.5"/><float name="alpha" value="0.1"/></bsdf>
  </shape>
  <shape type="obj" id="crossing_wheels">
    <string name="filename" value="car_wheels.obj"/>
    <animation name="to_world">
      <transform time="-0.1"><rotate y="1" angle="90"/><translate x="-9.0" y="0" z="15.5"/></transform>
      <transform time="0.7"><rotate y="1" angle="90"/><translate x="2.2" y="0" z="15.5"/></transform>
    </animation>
    <ref id="tyre"/>
  </shape>
</scene>
