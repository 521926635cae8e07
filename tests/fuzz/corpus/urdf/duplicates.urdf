<robot><link name="a"/><link name="a"/><joint name="j" type="hinge"/></robot>
