<scene version="3.0.0">
  <shape type="obj" id="tri">
    <string name="filename" value="meshes/tri.obj"/>
    <ref id="metal"/>
  </shape>
  <shape type="rectangle" id="floor">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="5"/></transform>
    <ref id="grey"/>
  </shape>
</scene>
