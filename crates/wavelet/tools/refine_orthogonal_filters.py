# Regenerates DB_DEC_LO, SYM_DEC_LO, COIF_DEC_LO of src/tables.rs: starting from the values tabulated by
# PyWavelets 0.x (accurate to ~1e-12, coif5 to ~1e-9), Gauss-Newton in 80-digit decimal arithmetic on the
# defining equations (orthonormality, sum sqrt2, wavelet vanishing moments incl. p = 0, coiflet scaling moments),
# then correct rounding to f64. Run with plain python3 (no packages) from crates/wavelet/.
# Reads the current tables from src/tables.rs, so running it again is a fixed point.
import re
src=open('src/tables.rs').read()
def block(name):
    i=src.index('pub const '+name)
    j=src.index('];\n',i)
    return src[i:j]
def parse_list_of_lists(b):
    # split by '&[' entries
    parts=b.split('&[')[1:]
    out=[]
    for p in parts:
        p=p[:p.index(']')]
        items=[x.strip() for x in p.replace('\n',' ').split(',') if x.strip()]
        if items and items[0]!='f64': out.append(items)
    return out
DB=parse_list_of_lists(block('DB_DEC_LO'))
SYM=parse_list_of_lists(block('SYM_DEC_LO'))
COIF=parse_list_of_lists(block('COIF_DEC_LO'))
IRR=parse_list_of_lists(block('IRRATIONAL_BIOR'))
from decimal import Decimal as D, getcontext
getcontext().prec=80
S2=D(2).sqrt()
def solve(A,b):
    n=len(A); M=[row[:]+[bb] for row,bb in zip(A,b)]
    for c in range(n):
        p=max(range(c,n),key=lambda r:abs(M[r][c])); M[c],M[p]=M[p],M[c]
        if M[c][c]==0: raise Exception('singular')
        for r in range(c+1,n):
            f=M[r][c]/M[c][c]
            if f: 
                for k in range(c,n+1): M[r][k]-=f*M[c][k]
    x=[D(0)]*n
    for c in range(n-1,-1,-1):
        x[c]=(M[c][n]-sum(M[c][k]*x[k] for k in range(c+1,n)))/M[c][c]
    return x
MU=D(10)**-40
def gauss_newton(v,res,iters=30):
    v=[D(x) for x in v]
    for it in range(iters):
        r=res(v); n=len(v); h=D(10)**-35
        J=[]
        for i in range(n):
            w=v[:]; w[i]+=h; ri=res(w)
            J.append([(a-b)/h for a,b in zip(ri,r)])  # J[i][eq]
        # normal equations: (J J^T) dv = -J r
        A=[[sum(J[i][e]*J[j][e] for e in range(len(r)))+(MU if i==j else 0) for j in range(n)] for i in range(n)]
        b=[-sum(J[i][e]*r[e] for e in range(len(r))) for i in range(n)]
        dv=solve(A,b)
        v=[a+b for a,b in zip(v,dv)]
    return v, max(abs(x) for x in res(v))
def ortho_res(vm, coif_shift=None, coif_order=0):
    def res(h):
        L=len(h); out=[]
        for m in range(L//2):
            out.append(sum(h[k]*h[k+2*m] for k in range(L-2*m))-(1 if m==0 else 0))
        out.append(sum(h)-S2)
        for p in range(0,vm):
            out.append(sum((-1)**k*(D(k)**p if p else D(1))*h[k] for k in range(L)))
        if coif_shift is not None:
            for p in range(1,coif_order):
                out.append(sum((D(k)-coif_shift)**p*h[k] for k in range(L)))
        return out
    return res
results={}
for N,row in enumerate(DB,start=2):
    h=[D(x) for x in row]
    v,r=gauss_newton(h,ortho_res(N))
    results['db%d'%N]=v
    print('db%d'%N,'resid %.1e'%r,'max change %.2e'%max(abs(a-b) for a,b in zip(v,h)))
for N,row in enumerate(SYM,start=2):
    h=[D(x) for x in row]
    v,r=gauss_newton(h,ortho_res(N))
    results['sym%d'%N]=v
    print('sym%d'%N,'resid %.1e'%r,'max change %.2e'%max(abs(a-b) for a,b in zip(v,h)))
for N,row in enumerate(COIF,start=1):
    h=[D(x) for x in row]
    c=sum(D(k)*h[k] for k in range(len(h)))/sum(h)
    c=D(round(c))
    v,r=gauss_newton(h,ortho_res(2*N,c,2*N))
    results['coif%d'%N]=v
    print('coif%d'%N,'shift',c,'resid %.1e'%r,'max change %.2e'%max(abs(a-b) for a,b in zip(v,h)))
import pickle
pickle.dump({k:[str(x) for x in v] for k,v in results.items()},open('/tmp/refined_filters.pkl','wb'))
print('db2', [repr(float(x)) for x in results['db2']])
print('db3[0]', repr(float(results['db3'][0])))
# (run after the orthogonal part above; reuses its solve() and gauss_newton())
S2=D(2).sqrt()
specs=[('4.4',4,4),('5.5',4,6),('6.8',8,6)]
out={}
for idx,(nm,zd,zr) in enumerate(specs):
    d0=[D(x) for x in IRR[2*idx]]; r0=[D(x) for x in IRR[2*idx+1]]; L=len(d0)
    dn=[i for i in range(L) if d0[i]!=0]; rn=[i for i in range(L) if r0[i]!=0]
    def unpack(v):
        d=[D(0)]*L; r=[D(0)]*L
        for j,i in enumerate(dn): d[i]=v[j]
        for j,i in enumerate(rn): r[i]=v[len(dn)+j]
        return d,r
    def res(v):
        d,r=unpack(v); o=[]
        for n in range(1,2*L-1,2):
            o.append(sum(r[j]*d[n-j] for j in range(L) if 0<=n-j<L)-(1 if n==L-1 else 0))
        o.append(sum(d)-S2); o.append(sum(r)-S2)
        for h,z,nz in ((d,zd,dn),(r,zr,rn)):
            for p in range(z):
                o.append(sum((-1)**k*(D(k)**p if p else D(1))*h[k] for k in range(L)))
            a,b=nz[0],nz[-1]
            for t in range(len(nz)//2):
                o.append(h[a+t]-h[b-t])
        return o
    v0=[d0[i] for i in dn]+[r0[i] for i in rn]
    v,rr=gauss_newton(v0,res)
    d,r=unpack(v)
    print(nm,'resid %.1e'%rr,'max change %.1e'%max(abs(a-b) for a,b in zip(v,v0)))
    out[nm]=(d,r)
for nm,(d,r) in out.items():
    print(nm)
    print('  dec', [repr(float(x)) for x in d])
    print('  rec', [repr(float(x)) for x in r])
