<robot name="r"><link name="a"><visual><geometry><mesh filename="/etc/passwd"/></geometry></visual></link></robot>
