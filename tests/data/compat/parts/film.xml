<film version="3.0.0" type="hdrfilm">
  <integer name="width" value="$res"/>
  <integer name="height" value="18"/>
  <integer name="crop_offset_x" value="2"/>
  <integer name="crop_offset_y" value="1"/>
  <integer name="crop_width" value="20"/>
  <integer name="crop_height" value="16"/>
  <string name="pixel_format" value="rgb"/>
  <string name="component_format" value="float16"/>
  <rfilter type="box"/>
</film>
