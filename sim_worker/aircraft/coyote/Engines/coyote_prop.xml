<?xml version="1.0"?>
<!-- Fixed-pitch 2-blade folding pusher propeller, 0.34 m diameter, pitch/diameter 1.3 (high-speed).
     Coefficients: a generic thin electric-prop curve (zero thrust at J = 1.3 for P/D = 1.0, peak efficiency
     about 0.8) stretched along J by the pitch ratio 1.3 with C_P scaled by the same factor (efficiency
     J Ct/Cp kept); extended into the windmilling region (docs/aircraft.md, propulsion). -->
<propeller name="coyote_prop">
  <ixx unit="KG*M2"> 0.0003 </ixx>
  <diameter unit="M"> 0.34 </diameter>
  <numblades> 2 </numblades>
  <gearratio> 1.0 </gearratio>
  <table name="C_THRUST" type="internal">
    <tableData>
       0.00    0.120
       0.26    0.117
       0.52    0.110
       0.78    0.096
       1.04    0.076
       1.30    0.050
       1.43    0.036
       1.56    0.021
       1.69    0.007
       1.82   -0.004
       1.95   -0.010
       2.21   -0.030
       2.60   -0.060
       3.90   -0.120
    </tableData>
  </table>
  <table name="C_POWER" type="internal">
    <tableData>
       0.00   0.1014
       0.26   0.1027
       0.52   0.1040
       0.78   0.1027
       1.04   0.0949
       1.30   0.0780
       1.43   0.0650
       1.56   0.0494
       1.69   0.0312
       1.82   0.0117
       1.95  -0.0052
       2.21  -0.0390
       2.60  -0.0910
       3.90  -0.2600
    </tableData>
  </table>
</propeller>
