
use std::time::Instant;
const TABLE: [(u64, u64); 128] = [
    (0x0000000000000000, 0x3FF0000000000000),
    (0x3C9B3B4F1A88BF6E, 0x3FEFF63DA9FB3335),
    (0xBC7160139CD8DC5D, 0x3FEFEC9A3E778061),
    (0xBC905E7A108766D1, 0x3FEFE315E86E7F85),
    (0x3C8CD2523567F613, 0x3FEFD9B0D3158574),
    (0xBC8BCE8023F98EFA, 0x3FEFD06B29DDF6DE),
    (0x3C60F74E61E6C861, 0x3FEFC74518759BC8),
    (0x3C90A3E45B33D399, 0x3FEFBE3ECAC6F383),
    (0x3C979AA65D837B6D, 0x3FEFB5586CF9890F),
    (0x3C8EB51A92FDEFFC, 0x3FEFAC922B7247F7),
    (0x3C3EBE3D702F9CD1, 0x3FEFA3EC32D3D1A2),
    (0xBC6A033489906E0B, 0x3FEF9B66AFFED31B),
    (0xBC9556522A2FBD0E, 0x3FEF9301D0125B51),
    (0xBC5080EF8C4EEA55, 0x3FEF8ABDC06C31CC),
    (0xBC91C923B9D5F416, 0x3FEF829AAEA92DE0),
    (0x3C80D3E3E95C55AF, 0x3FEF7A98C8A58E51),
    (0xBC801B15EAA59348, 0x3FEF72B83C7D517B),
    (0xBC8F1FF055DE323D, 0x3FEF6AF9388C8DEA),
    (0x3C8B898C3F1353BF, 0x3FEF635BEB6FCB75),
    (0xBC96D99C7611EB26, 0x3FEF5BE084045CD4),
    (0x3C9AECF73E3A2F60, 0x3FEF54873168B9AA),
    (0xBC8FE782CB86389D, 0x3FEF4D5022FCD91D),
    (0x3C8A6F4144A6C38D, 0x3FEF463B88628CD6),
    (0x3C807A05B0E4047D, 0x3FEF3F49917DDC96),
    (0x3C968EFDE3A8A894, 0x3FEF387A6E756238),
    (0x3C875E18F274487D, 0x3FEF31CE4FB2A63F),
    (0x3C80472B981FE7F2, 0x3FEF2B4565E27CDD),
    (0xBC96B87B3F71085E, 0x3FEF24DFE1F56381),
    (0x3C82F7E16D09AB31, 0x3FEF1E9DF51FDEE1),
    (0xBC3D219B1A6FBFFA, 0x3FEF187FD0DAD990),
    (0x3C8B3782720C0AB4, 0x3FEF1285A6E4030B),
    (0x3C6E149289CECB8F, 0x3FEF0CAFA93E2F56),
    (0x3C834D754DB0ABB6, 0x3FEF06FE0A31B715),
    (0x3C864201E2AC744C, 0x3FEF0170FC4CD831),
    (0x3C8FDD395DD3F84A, 0x3FEEFC08B26416FF),
    (0xBC86A3803B8E5B04, 0x3FEEF6C55F929FF1),
    (0xBC924AEDCC4B5068, 0x3FEEF1A7373AA9CB),
    (0xBC9907F81B512D8E, 0x3FEEECAE6D05D866),
    (0xBC71D1E83E9436D2, 0x3FEEE7DB34E59FF7),
    (0xBC991919B3CE1B15, 0x3FEEE32DC313A8E5),
    (0x3C859F48A72A4C6D, 0x3FEEDEA64C123422),
    (0xBC9312607A28698A, 0x3FEEDA4504AC801C),
    (0xBC58A78F4817895B, 0x3FEED60A21F72E2A),
    (0xBC7C2C9B67499A1B, 0x3FEED1F5D950A897),
    (0x3C4363ED60C2AC11, 0x3FEECE086061892D),
    (0x3C9666093B0664EF, 0x3FEECA41ED1D0057),
    (0x3C6ECCE1DAA10379, 0x3FEEC6A2B5C13CD0),
    (0x3C93FF8E3F0F1230, 0x3FEEC32AF0D7D3DE),
    (0x3C7690CEBB7AAFB0, 0x3FEEBFDAD5362A27),
    (0x3C931DBDEB54E077, 0x3FEEBCB299FDDD0D),
    (0xBC8F94340071A38E, 0x3FEEB9B2769D2CA7),
    (0xBC87DECCDC93A349, 0x3FEEB6DAA2CF6642),
    (0xBC78DEC6BD0F385F, 0x3FEEB42B569D4F82),
    (0xBC861246EC7B5CF6, 0x3FEEB1A4CA5D920F),
    (0x3C93350518FDD78E, 0x3FEEAF4736B527DA),
    (0x3C7B98B72F8A9B05, 0x3FEEAD12D497C7FD),
    (0x3C9063E1E21C5409, 0x3FEEAB07DD485429),
    (0x3C34C7855019C6EA, 0x3FEEA9268A5946B7),
    (0x3C9432E62B64C035, 0x3FEEA76F15AD2148),
    (0xBC8CE44A6199769F, 0x3FEEA5E1B976DC09),
    (0xBC8C33C53BEF4DA8, 0x3FEEA47EB03A5585),
    (0xBC845378892BE9AE, 0x3FEEA34634CCC320),
    (0xBC93CEDD78565858, 0x3FEEA23882552225),
    (0x3C5710AA807E1964, 0x3FEEA155D44CA973),
    (0xBC93B3EFBF5E2228, 0x3FEEA09E667F3BCD),
    (0xBC6A12AD8734B982, 0x3FEEA012750BDABF),
    (0xBC6367EFB86DA9EE, 0x3FEE9FB23C651A2F),
    (0xBC80DC3D54E08851, 0x3FEE9F7DF9519484),
    (0xBC781F647E5A3ECF, 0x3FEE9F75E8EC5F74),
    (0xBC86EE4AC08B7DB0, 0x3FEE9F9A48A58174),
    (0xBC8619321E55E68A, 0x3FEE9FEB564267C9),
    (0x3C909CCB5E09D4D3, 0x3FEEA0694FDE5D3F),
    (0xBC7B32DCB94DA51D, 0x3FEEA11473EB0187),
    (0x3C94ECFD5467C06B, 0x3FEEA1ED0130C132),
    (0x3C65EBE1ABD66C55, 0x3FEEA2F336CF4E62),
    (0xBC88A1C52FB3CF42, 0x3FEEA427543E1A12),
    (0xBC9369B6F13B3734, 0x3FEEA589994CCE13),
    (0xBC805E843A19FF1E, 0x3FEEA71A4623C7AD),
    (0xBC94D450D872576E, 0x3FEEA8D99B4492ED),
    (0x3C90AD675B0E8A00, 0x3FEEAAC7D98A6699),
    (0x3C8DB72FC1F0EAB4, 0x3FEEACE5422AA0DB),
    (0xBC65B6609CC5E7FF, 0x3FEEAF3216B5448C),
    (0x3C7BF68359F35F44, 0x3FEEB1AE99157736),
    (0xBC93091FA71E3D83, 0x3FEEB45B0B91FFC6),
    (0xBC5DA9B88B6C1E29, 0x3FEEB737B0CDC5E5),
    (0xBC6C23F97C90B959, 0x3FEEBA44CBC8520F),
    (0xBC92434322F4F9AA, 0x3FEEBD829FDE4E50),
    (0xBC85CA6CD7668E4B, 0x3FEEC0F170CA07BA),
    (0x3C71AFFC2B91CE27, 0x3FEEC49182A3F090),
    (0x3C6DD235E10A73BB, 0x3FEEC86319E32323),
    (0xBC87C50422622263, 0x3FEECC667B5DE565),
    (0x3C8B1C86E3E231D5, 0x3FEED09BEC4A2D33),
    (0xBC91BBD1D3BCBB15, 0x3FEED503B23E255D),
    (0x3C90CC319CEE31D2, 0x3FEED99E1330B358),
    (0x3C8469846E735AB3, 0x3FEEDE6B5579FDBF),
    (0xBC82DFCD978E9DB4, 0x3FEEE36BBFD3F37A),
    (0x3C8C1A7792CB3387, 0x3FEEE89F995AD3AD),
    (0xBC907B8F4AD1D9FA, 0x3FEEEE07298DB666),
    (0xBC55C3D956DCAEBA, 0x3FEEF3A2B84F15FB),
    (0xBC90A40E3DA6F640, 0x3FEEF9728DE5593A),
    (0xBC68D6F438AD9334, 0x3FEEFF76F2FB5E47),
    (0xBC91EEE26B588A35, 0x3FEF05B030A1064A),
    (0x3C74FFD70A5FDDCD, 0x3FEF0C1E904BC1D2),
    (0xBC91BDFBFA9298AC, 0x3FEF12C25BD71E09),
    (0x3C736EAE30AF0CB3, 0x3FEF199BDD85529C),
    (0x3C8EE3325C9FFD94, 0x3FEF20AB5FFFD07A),
    (0x3C84E08FD10959AC, 0x3FEF27F12E57D14B),
    (0x3C63CDAF384E1A67, 0x3FEF2F6D9406E7B5),
    (0x3C676B2C6C921968, 0x3FEF3720DCEF9069),
    (0xBC808A1883CCB5D2, 0x3FEF3F0B555DC3FA),
    (0xBC8FAD5D3FFFFA6F, 0x3FEF472D4A07897C),
    (0xBC900DAE3875A949, 0x3FEF4F87080D89F2),
    (0x3C74A385A63D07A7, 0x3FEF5818DCFBA487),
    (0xBC82919E2040220F, 0x3FEF60E316C98398),
    (0x3C8E5A50D5C192AC, 0x3FEF69E603DB3285),
    (0x3C843A59AC016B4B, 0x3FEF7321F301B460),
    (0xBC82D52107B43E1F, 0x3FEF7C97337B9B5F),
    (0xBC892AB93B470DC9, 0x3FEF864614F5A129),
    (0x3C74B604603A88D3, 0x3FEF902EE78B3FF6),
    (0x3C83C5EC519D7271, 0x3FEF9A51FBC74C83),
    (0xBC8FF7128FD391F0, 0x3FEFA4AFA2A490DA),
    (0xBC8DAE98E223747D, 0x3FEFAF482D8E67F1),
    (0x3C8EC3BC41AA2008, 0x3FEFBA1BEE615A27),
    (0x3C842B94C3A9EB32, 0x3FEFC52B376BBA97),
    (0x3C8A64A931D185EE, 0x3FEFD0765B6E4540),
    (0xBC8E37BAE43BE3ED, 0x3FEFDBFDAD9CBE14),
    (0x3C77893B4D91CD9D, 0x3FEFE7C1819E90D8),
    (0x3C5305C14160CC89, 0x3FEFF3C22B8F71F1),
];
const INV_LN2_N: f64 = f64::from_bits(0x40671547652b82fe);
const LN2_HI_N: f64 = f64::from_bits(0x3f762e42fefa0000);
const LN2_LO_N: f64 = f64::from_bits(0x3d0cf79abc9e3b3a);
const SHIFT: f64 = 6_755_399_441_055_744.0;
const MIN_ARG: f64 = -708.396_418_532_264_1;
const C2: f64 = 0.5; const C3: f64 = 1.0/6.0; const C4: f64 = 1.0/24.0; const C5: f64 = 1.0/120.0;
#[inline(always)]
fn exp_t(x: f64) -> f64 {
    let z = x * INV_LN2_N;
    let kd = z + SHIFT;
    let ki = kd.to_bits();
    let kd = kd - SHIFT;
    let r = (x - kd * LN2_HI_N) - kd * LN2_LO_N;
    let j = (ki & 127) as usize;
    let (tau, sb) = TABLE[j];
    let scale = f64::from_bits(sb.wrapping_add(ki << 45));
    let r2 = r * r;
    let tmp = f64::from_bits(tau) + r + r2 * (C2 + r * C3) + r2 * r2 * (C4 + r * C5);
    if x >= MIN_ARG { scale + scale * tmp } else { 0.0 }
}
#[target_feature(enable = "avx2")]
fn slice_t_avx2(x: &mut [f64]) { for q in x.iter_mut() { *q = exp_t(*q); } }
#[target_feature(enable = "avx2")]
fn slice_cur_avx2(x: &mut [f64]) { soft_planner::Isa::Avx2.exp_nonpositive_in_place(x) }
#[target_feature(enable = "avx2")]
unsafe fn slice_t_gather(x: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = x.len() / 4 * 4;
    let base = TABLE.as_ptr() as *const f64;
    let (inv, hi, lo, sh, mn) = (_mm256_set1_pd(INV_LN2_N), _mm256_set1_pd(LN2_HI_N), _mm256_set1_pd(LN2_LO_N), _mm256_set1_pd(SHIFT), _mm256_set1_pd(MIN_ARG));
    let (c2, c3, c4, c5) = (_mm256_set1_pd(C2), _mm256_set1_pd(C3), _mm256_set1_pd(C4), _mm256_set1_pd(C5));
    let mask = _mm256_set1_epi64x(127);
    let mut i = 0;
    while i < n {
        let p = x.as_mut_ptr().add(i);
        let xv = _mm256_loadu_pd(p);
        let kd = _mm256_add_pd(_mm256_mul_pd(xv, inv), sh);
        let ki = _mm256_castpd_si256(kd);
        let kd = _mm256_sub_pd(kd, sh);
        let r = _mm256_sub_pd(_mm256_sub_pd(xv, _mm256_mul_pd(kd, hi)), _mm256_mul_pd(kd, lo));
        let j2 = _mm256_slli_epi64(_mm256_and_si256(ki, mask), 1);
        let tau = _mm256_i64gather_pd::<8>(base, j2);
        let sb = _mm256_i64gather_epi64::<8>(base.add(1) as *const i64, j2);
        let scale = _mm256_castsi256_pd(_mm256_add_epi64(sb, _mm256_slli_epi64(ki, 45)));
        let r2 = _mm256_mul_pd(r, r);
        let t = _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(tau, r), _mm256_mul_pd(r2, _mm256_add_pd(c2, _mm256_mul_pd(r, c3)))),
            _mm256_mul_pd(_mm256_mul_pd(r2, r2), _mm256_add_pd(c4, _mm256_mul_pd(r, c5))));
        let res = _mm256_add_pd(scale, _mm256_mul_pd(scale, t));
        let ok = _mm256_cmp_pd::<_CMP_GE_OQ>(xv, mn);
        _mm256_storeu_pd(p, _mm256_and_pd(res, ok));
        i += 4;
    }
    for q in &mut x[n..] { *q = exp_t(*q); }
}

const LOG2E: f64 = std::f64::consts::LOG2_E;
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
const ROUND: f64 = 6_755_399_441_055_744.0;
#[inline(always)]
fn taylor13_fma(r: f64) -> f64 {
    const C: [f64; 12] = [0.5, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0, 1.0 / 5_040.0, 1.0 / 40_320.0, 1.0 / 362_880.0, 1.0 / 3_628_800.0, 1.0 / 39_916_800.0, 1.0 / 479_001_600.0, 1.0 / 6_227_020_800.0];
    let r2 = r * r; let r4 = r2 * r2; let r8 = r4 * r4;
    let a0 = C[1].mul_add(r, C[0]); let a1 = C[3].mul_add(r, C[2]); let a2 = C[5].mul_add(r, C[4]);
    let a3 = C[7].mul_add(r, C[6]); let a4 = C[9].mul_add(r, C[8]); let a5 = C[11].mul_add(r, C[10]);
    let b0 = a1.mul_add(r2, a0); let b1 = a3.mul_add(r2, a2); let b2 = a5.mul_add(r2, a4);
    let p = b2.mul_add(r8, b1.mul_add(r4, b0));
    1.0 + r2.mul_add(p, r)
}
#[inline(always)]
fn exp_fma(x: f64) -> f64 {
    let y = x.mul_add(LOG2E, ROUND);
    let k = y - ROUND;
    let r = (-k).mul_add(LN2_LO, (-k).mul_add(LN2_HI, x));
    let p = taylor13_fma(r);
    let ki = y.to_bits().wrapping_sub(ROUND.to_bits()) as i64;
    let scale = f64::from_bits(((ki + 1023) as u64) << 52);
    if x >= MIN_ARG { p * scale } else { 0.0 }
}
#[target_feature(enable = "avx2,fma")]
fn slice_fma(x: &mut [f64]) { for q in x.iter_mut() { *q = exp_fma(*q); } }
fn slice_fma_soft(x: &mut [f64]) { for q in x.iter_mut() { *q = exp_fma(*q); } }
#[inline(always)]
fn exp_t_fma(x: f64) -> f64 {
    let kd = x.mul_add(INV_LN2_N, SHIFT);
    let ki = kd.to_bits();
    let kd = kd - SHIFT;
    let r = (-kd).mul_add(LN2_LO_N, (-kd).mul_add(LN2_HI_N, x));
    let j = (ki & 127) as usize;
    let (tau, sb) = TABLE[j];
    let scale = f64::from_bits(sb.wrapping_add(ki << 45));
    let r2 = r * r;
    let tmp = r2.mul_add(C3.mul_add(r, C2), f64::from_bits(tau) + r) + (r2 * r2) * C5.mul_add(r, C4);
    if x >= MIN_ARG { scale.mul_add(tmp, scale) } else { 0.0 }
}
#[target_feature(enable = "avx2,fma")]
fn slice_t_fma(x: &mut [f64]) { for q in x.iter_mut() { *q = exp_t_fma(*q); } }

#[target_feature(enable = "avx2,fma")]
unsafe fn slice_t_gather_fma(x: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = x.len() / 4 * 4;
    let base = TABLE.as_ptr() as *const f64;
    let (inv, nhi, nlo, sh, mn) = (_mm256_set1_pd(INV_LN2_N), _mm256_set1_pd(-LN2_HI_N), _mm256_set1_pd(-LN2_LO_N), _mm256_set1_pd(SHIFT), _mm256_set1_pd(MIN_ARG));
    let (c2, c3, c4, c5) = (_mm256_set1_pd(C2), _mm256_set1_pd(C3), _mm256_set1_pd(C4), _mm256_set1_pd(C5));
    let mask = _mm256_set1_epi64x(127);
    let mut i = 0;
    while i < n {
        let p = x.as_mut_ptr().add(i);
        let xv = _mm256_loadu_pd(p);
        let kd = _mm256_fmadd_pd(xv, inv, sh);
        let ki = _mm256_castpd_si256(kd);
        let kd = _mm256_sub_pd(kd, sh);
        let r = _mm256_fmadd_pd(kd, nlo, _mm256_fmadd_pd(kd, nhi, xv));
        let j2 = _mm256_slli_epi64(_mm256_and_si256(ki, mask), 1);
        let tau = _mm256_i64gather_pd::<8>(base, j2);
        let sb = _mm256_i64gather_epi64::<8>(base.add(1) as *const i64, j2);
        let scale = _mm256_castsi256_pd(_mm256_add_epi64(sb, _mm256_slli_epi64(ki, 45)));
        let r2 = _mm256_mul_pd(r, r);
        let t = _mm256_add_pd(_mm256_fmadd_pd(r2, _mm256_fmadd_pd(c3, r, c2), _mm256_add_pd(tau, r)),
            _mm256_mul_pd(_mm256_mul_pd(r2, r2), _mm256_fmadd_pd(c5, r, c4)));
        let res = _mm256_fmadd_pd(scale, t, scale);
        let ok = _mm256_cmp_pd::<_CMP_GE_OQ>(xv, mn);
        _mm256_storeu_pd(p, _mm256_and_pd(res, ok));
        i += 4;
    }
    for q in &mut x[n..] { *q = exp_t_fma(*q); }
}

const TC: [f64; 14] = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0, 1.0 / 5_040.0, 1.0 / 40_320.0, 1.0 / 362_880.0, 1.0 / 3_628_800.0, 1.0 / 39_916_800.0, 1.0 / 479_001_600.0, 1.0 / 6_227_020_800.0];
#[inline(always)]
fn exp_fma_poly(x: f64, poly: impl Fn(f64) -> f64) -> f64 {
    let y = x.mul_add(LOG2E, ROUND);
    let k = y - ROUND;
    let r = (-k).mul_add(LN2_LO, (-k).mul_add(LN2_HI, x));
    let p = poly(r);
    let ki = y.to_bits().wrapping_sub(ROUND.to_bits()) as i64;
    let scale = f64::from_bits(((ki + 1023) as u64) << 52);
    if x >= MIN_ARG { p * scale } else { 0.0 }
}
#[inline(always)]
fn horner_rest(r: f64) -> f64 {
    // 1 + (r + r2 * P(r)), P = sum_{i=2..13} r^{i-2}/i! by Horner
    let mut p = TC[13];
    for i in (2..13).rev() { p = p.mul_add(r, TC[i]); }
    1.0 + (r * r).mul_add(p, r)
}
#[inline(always)]
fn evenodd_rest(r: f64) -> f64 {
    // P(r) = sum_{i=0..11} c_{i+2} r^i = E(r2) + r O(r2)
    let r2 = r * r;
    let mut e = TC[12]; // c_{2+10}
    let mut o = TC[13]; // c_{2+11}
    for i in (0..5).rev() { e = e.mul_add(r2, TC[2 + 2 * i]); o = o.mul_add(r2, TC[3 + 2 * i]); }
    let p = o.mul_add(r, e);
    1.0 + r2.mul_add(p, r)
}
#[target_feature(enable = "avx2,fma")]
fn slice_horner(x: &mut [f64]) { for q in x.iter_mut() { *q = exp_fma_poly(*q, horner_rest); } }
#[target_feature(enable = "avx2,fma")]
fn slice_evenodd(x: &mut [f64]) { for q in x.iter_mut() { *q = exp_fma_poly(*q, evenodd_rest); } }
fn bench(name: &str, f: &dyn Fn(&mut [f64])) {
    let mut x: Vec<f64> = (0..72).map(|i| -((i % 17) as f64) / 17.0).collect();
    let mut best = f64::MAX;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..200_000 { f(&mut x); for q in x.iter_mut() { *q -= 1.0; } }
        best = best.min(t.elapsed().as_secs_f64());
    }
    eprintln!("{name}: {:.3} ns/value  ({})", best / (200_000.0 * 72.0) * 1e9, x.iter().sum::<f64>());
}
fn main() {
    // accuracy
    let mut worst = 0i64; let mut worst_c = 0i64; let mut diff_g = 0usize;
    let n = 6_000_000;
    let mut xs: Vec<f64> = (0..n).map(|i| -708.39 * ((i as f64 * 0.6180339887498949) % 1.0).powi(3)).collect();
    xs.extend([0.0, -0.0, -1e-300, -1e-17, -708.39, -708.3964185322641, -700.0, -0.5, -0.34657359027997264]);
    let mut a = xs.clone(); unsafe { slice_t_avx2(&mut a) };
    let mut g = xs.clone(); unsafe { slice_t_gather(&mut g) };
    let mut c = xs.clone(); unsafe { slice_cur_avx2(&mut c) };
    for i in 0..xs.len() {
        let e = xs[i].exp();
        let d = (a[i].to_bits() as i64 - e.to_bits() as i64).abs(); worst = worst.max(d);
        let d2 = (c[i].to_bits() as i64 - e.to_bits() as i64).abs(); worst_c = worst_c.max(d2);
        if a[i].to_bits() != g[i].to_bits() { diff_g += 1; }
        if a[i].to_bits() != exp_t(xs[i]).to_bits() { panic!("vec != scalar at {}", xs[i]); }
    }
    let exact = (0..xs.len()).filter(|&i| a[i] == xs[i].exp()).count();
    eprintln!("table: worst {worst} ulp, exact {:.4}; current worst {worst_c}; gather differs {diff_g}; exp(0) = {}", exact as f64 / xs.len() as f64, exp_t(0.0));
    let mut f = xs.clone(); unsafe { slice_fma(&mut f) };
    let mut fs = xs.clone(); slice_fma_soft(&mut fs);
    let mut tf = xs.clone(); unsafe { slice_t_fma(&mut tf) };
    let wf = (0..xs.len()).map(|i| (f[i].to_bits() as i64 - xs[i].exp().to_bits() as i64).abs()).max().unwrap();
    let wt = (0..xs.len()).map(|i| (tf[i].to_bits() as i64 - xs[i].exp().to_bits() as i64).abs()).max().unwrap();
    let same = (0..xs.len()).all(|i| f[i].to_bits() == fs[i].to_bits());
    let exf = (0..xs.len()).filter(|&i| f[i] == xs[i].exp()).count() as f64 / xs.len() as f64;
    eprintln!("fma taylor: worst {wf} ulp exact {exf:.4}, soft == hard: {same}; table fma worst {wt}");
    bench("current (avx2 autovec)", &|x| unsafe { slice_cur_avx2(x) });
    bench("table (avx2 autovec)", &|x| unsafe { slice_t_avx2(x) });
    bench("table (avx2 gather)", &|x| unsafe { slice_t_gather(x) });
    bench("taylor13 fma (avx2,fma)", &|x| unsafe { slice_fma(x) });
    bench("table fma autovec (avx2,fma)", &|x| unsafe { slice_t_fma(x) });
    bench("table fma gather", &|x| unsafe { slice_t_gather_fma(x) });
    bench("horner fma", &|x| unsafe { slice_horner(x) });
    bench("even-odd fma", &|x| unsafe { slice_evenodd(x) });
    for (name, f) in [("horner", slice_horner as unsafe fn(&mut [f64])), ("evenodd", slice_evenodd)] {
        let mut h = xs.clone(); unsafe { f(&mut h) };
        let w = (0..xs.len()).map(|i| (h[i].to_bits() as i64 - xs[i].exp().to_bits() as i64).abs()).max().unwrap();
        let ex = (0..xs.len()).filter(|&i| h[i] == xs[i].exp()).count() as f64 / xs.len() as f64;
        eprintln!("{name}: worst {w} ulp, exact {ex:.4}");
    }
    let mut tg = xs.clone(); unsafe { slice_t_gather_fma(&mut tg) };
    eprintln!("table fma gather == scalar table fma: {}", (0..xs.len()).all(|i| tg[i].to_bits() == tf[i].to_bits()));
}

