within PDO.Functions;
function cantileverRoots "Spatial frequencies Omega_i: roots of cos(Omega)*cosh(Omega) = -1"
  input Integer M(min = 1) "Number of modes";
  output Real Omega[M](each unit = "1") "Roots Omega_1 ... Omega_M (dimensionless)";
protected
  Real lo(unit = "1") "Lower end of the bracket";
  Real hi(unit = "1") "Upper end of the bracket";
  Real mid(unit = "1") "Midpoint";
  Real glo(unit = "1") "Characteristic function at lo";
  Real gmid(unit = "1") "Characteristic function at mid";
algorithm
  for i in 1:M loop
    lo := (i - 1)*3.141592653589793;
    hi := i*3.141592653589793;
    glo := cos(lo) + 2*exp(-lo)/(1 + exp(-2*lo));
    for k in 1:100 loop
      mid := 0.5*(lo + hi);
      gmid := cos(mid) + 2*exp(-mid)/(1 + exp(-2*mid));
      if (gmid > 0) == (glo > 0) then
        lo := mid;
        glo := gmid;
      else
        hi := mid;
      end if;
    end for;
    Omega[i] := 0.5*(lo + hi);
  end for;
  annotation (Documentation(info="<html>
<p>The roots of cos &Omega; cosh &Omega; = &minus;1 (eq. (5)), found by bisection of the
equivalent, overflow-free cos &Omega; + sech &Omega; = 0, with sech &Omega; =
2e<sup>&minus;&Omega;</sup>/(1 + e<sup>&minus;2&Omega;</sup>). The bracket
[(i&minus;1)&pi;, i&pi;] holds exactly one root; 100 halvings reach the last bit of a
double. &Omega;<sub>1</sub> = 1.8751040687, &Omega;<sub>2</sub> = 4.6940911330;
the temporal angular frequencies are &Omega;<sub>i</sub><sup>2</sup>.</p>
</html>"));
end cantileverRoots;
