<scene version="3.0.0">
  <sensor type="perspective" id="cam">
    <float name="fov" value="35"/>
    <string name="fov_axis" value="y"/>
    <float name="near_clip" value="0.05"/>
    <float name="far_clip" value="500"/>
    <float name="principal_point_offset_x" value="0.05"/>
    <float name="principal_point_offset_y" value="-0.03"/>
    <float name="focus_distance" value="4"/>
    <float name="shutter_open" value="0"/>
    <float name="shutter_close" value="0"/>
    <transform name="to_world"><lookat origin="0, 1, -5" target="0, 0.5, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <include filename="film.xml"/>
  </sensor>
</scene>
