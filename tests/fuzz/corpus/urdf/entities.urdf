<?xml version="1.0"?>
<!DOCTYPE robot>
<!-- comment -->
<robot name="r&amp;d"><link name="a&#10;b"/><link name="c&#x9;"/><joint name="j&lt;" type="continuous"><parent link="a&#10;b"/><child link="c&#x9;"/><origin xyz=" 1	2
3 "/><![CDATA[ <x> ]]></joint></robot>
