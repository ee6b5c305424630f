<?xml version="1.0"?>
<opencv_storage>
<image_width>64</image_width>
<image_height>43</image_height>
<M1 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    8.6319762483130901e+01 0. 2.4951616734143052e+01 0.
    8.6319762483130901e+01 2.1426712273641851e+01 0. 0. 1.</data></M1>
<D1 type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    1.0000000000000000e-02 -1.0000000000000000e-03 0. 0. 0.</data></D1>
<M2 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    8.6319762483130901e+01 0. 2.7782645074224021e+01 0.
    8.6319762483130901e+01 2.1426712273641851e+01 0. 0. 1.</data></M2>
<D2 type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    0. 0. 0. 0. 0.</data></D2>
<R type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    9.9994950044187347e-01 -1.0099824125921763e-03
    -9.9988250096687166e-03 9.8998258759157320e-04
    9.9999750002187493e-01 -2.0049649564339001e-03
    1.0000824992168776e-02 1.9949650439335990e-03 9.9994800045499843e-01</data></R>
<T type_id="opencv-matrix">
  <rows>3</rows>
  <cols>1</cols>
  <dt>d</dt>
  <data>
    -1.9300100000000001e-01 5.0000000000000001e-04 0.</data></T>
<n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n><n>1</n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n></n>
</opencv_storage>
